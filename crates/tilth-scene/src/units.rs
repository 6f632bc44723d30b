//! Quantities with units, as researchers write them: `"10 mm"`, `"2650 kg/m3"`, `"20 deg"`.
//!
//! A quantity is a TOML string `"<number> <unit>"`; it is converted to SI when it is
//! deserialized, so a wrong unit is reported with the line and key of the value. Plain
//! (dimensionless) values are TOML numbers. Range rules (positive radius, damping in
//! [0, 1), …) are part of the types, so they are checked — and located — the same way.

use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::Deserialize;
use std::f64::consts::PI;
use std::fmt;
use std::marker::PhantomData;

/// A physical dimension: its name, an example value and the units it accepts.
pub trait Dimension {
    /// "a length", "a stiffness", …
    const WHAT: &'static str;
    /// An example written the way a scenario would, e.g. `10 mm`.
    const EXAMPLE: &'static str;
    /// Accepted units and their factor to SI. The first `SHOWN` are listed in messages;
    /// the rest are spelling aliases.
    const UNITS: &'static [(&'static str, f64)];
    const SHOWN: usize;
}

macro_rules! dimension {
    ($(#[$doc:meta])* $name:ident, $what:expr, $example:expr, shown = $shown:expr, [$(($u:expr, $f:expr)),* $(,)?]) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub struct $name;
        impl Dimension for $name {
            const WHAT: &'static str = $what;
            const EXAMPLE: &'static str = $example;
            const UNITS: &'static [(&'static str, f64)] = &[$(($u, $f)),*];
            const SHOWN: usize = $shown;
        }
    };
}

dimension!(
    /// Length [m].
    Length, "a length", "10 mm", shown = 5,
    [("m", 1.0), ("cm", 1e-2), ("mm", 1e-3), ("um", 1e-6), ("km", 1e3), ("µm", 1e-6), ("μm", 1e-6)]
);
dimension!(
    /// Time [s].
    Time, "a time", "1e-5 s", shown = 3,
    [("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("µs", 1e-6), ("μs", 1e-6), ("min", 60.0), ("h", 3600.0)]
);
dimension!(
    /// Speed [m/s].
    Speed, "a speed", "8 km/h", shown = 3,
    [("m/s", 1.0), ("km/h", 1000.0 / 3600.0), ("mm/s", 1e-3)]
);
dimension!(
    /// Acceleration [m/s²].
    Acceleration, "an acceleration", "9.81 m/s2", shown = 2,
    [("m/s2", 1.0), ("m/s^2", 1.0)]
);
dimension!(
    /// Density [kg/m³].
    Density, "a density", "2650 kg/m3", shown = 4,
    [("kg/m3", 1.0), ("kg/m^3", 1.0), ("g/cm3", 1e3), ("Mg/m3", 1e3), ("g/cm^3", 1e3), ("Mg/m^3", 1e3)]
);
dimension!(
    /// Mass [kg].
    Mass, "a mass", "1 kg", shown = 2,
    [("kg", 1.0), ("g", 1e-3)]
);
dimension!(
    /// Force [N].
    Force, "a force", "10 N", shown = 2,
    [("N", 1.0), ("kN", 1e3)]
);
dimension!(
    /// Spring stiffness [N/m].
    Stiffness, "a stiffness", "1e5 N/m", shown = 3,
    [("N/m", 1.0), ("kN/m", 1e3), ("MN/m", 1e6)]
);
dimension!(
    /// Pressure, modulus or strength [Pa].
    Pressure, "a pressure or modulus", "1e8 Pa", shown = 4,
    [("Pa", 1.0), ("kPa", 1e3), ("MPa", 1e6), ("GPa", 1e9)]
);
dimension!(
    /// Stiffness per unit area of a bond [Pa/m = N/m³].
    StiffnessPerArea, "a bond stiffness per area", "4.95e7 Pa/m", shown = 5,
    [("Pa/m", 1.0), ("kPa/m", 1e3), ("MPa/m", 1e6), ("GPa/m", 1e9), ("N/m3", 1.0), ("N/m^3", 1.0)]
);
dimension!(
    /// Angle [rad].
    Angle, "an angle", "20 deg", shown = 2,
    [("deg", PI / 180.0), ("rad", 1.0), ("°", PI / 180.0)]
);
dimension!(
    /// Torque [N·m].
    Torque, "a torque", "0.77 N m", shown = 3,
    [("N m", 1.0), ("N·m", 1.0), ("N*m", 1.0), ("mN m", 1e-3)]
);
dimension!(
    /// Angular velocity [rad/s].
    AngularVelocity, "an angular velocity", "70 rpm", shown = 3,
    [("rad/s", 1.0), ("rpm", 2.0 * PI / 60.0), ("deg/s", PI / 180.0)]
);

/// The units of `D` as listed in messages: `m, cm, mm, um, km`.
pub fn unit_list<D: Dimension>() -> String {
    D::UNITS[..D::SHOWN].iter().map(|(u, _)| *u).collect::<Vec<_>>().join(", ")
}

/// What a quantity of dimension `D` should look like: `a length such as "10 mm" (units: m, cm, mm, um, km)`.
pub fn expectation<D: Dimension>() -> String {
    format!("{} such as \"{}\" (units: {})", D::WHAT, D::EXAMPLE, unit_list::<D>())
}

/// Parses `"<number> <unit>"` into SI. The space may be left out (`"10mm"`).
/// Errors name the value and what is allowed.
pub fn parse_quantity<D: Dimension>(text: &str) -> Result<f64, String> {
    let fail = || format!("expected {}, got \"{}\"", expectation::<D>(), text);
    let t = text.trim();
    let (num, unit) = match t.find(char::is_whitespace) {
        Some(i) => (t[..i].trim(), t[i..].trim()),
        None => split_glued(t).ok_or_else(fail)?,
    };
    if unit.is_empty() {
        return Err(fail());
    }
    let value: f64 = num.parse().map_err(|_| fail())?;
    let factor = D::UNITS.iter().find(|(u, _)| *u == unit).map(|(_, f)| *f).ok_or_else(fail)?;
    let si = value * factor;
    if !si.is_finite() {
        let why = if num.bytes().any(|b| b.is_ascii_digit()) {
            "is too large (beyond ±1.8e308 in SI units)"
        } else {
            "is not a finite number"
        };
        return Err(format!("\"{text}\": {num} {why}; expected {}", expectation::<D>()));
    }
    Ok(si)
}

/// Splits `"10mm"` into `("10", "mm")`: the longest prefix that is a number.
fn split_glued(t: &str) -> Option<(&str, &str)> {
    let mut best = None;
    for (i, _) in t.char_indices().skip(1) {
        if t[..i].parse::<f64>().is_ok() {
            best = Some(i);
        }
    }
    best.map(|i| (&t[..i], &t[i..]))
}

/// A range rule on a value.
pub trait Bound {
    /// `None` when `v` is allowed, else the rule (`"must be positive"`).
    fn violation(v: f64) -> Option<&'static str>;
}

/// Any finite value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AnyValue;
/// `v > 0`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Positive;
/// `v ≥ 0`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NonNegative;
/// `0 ≤ v < 1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UnitHalfOpen;
/// `0 < v ≤ 1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UnitOpenClosed;
/// `0 ≤ v ≤ 1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UnitClosed;

impl Bound for AnyValue {
    fn violation(_: f64) -> Option<&'static str> {
        None
    }
}
impl Bound for Positive {
    fn violation(v: f64) -> Option<&'static str> {
        (v <= 0.0).then_some("must be positive")
    }
}
impl Bound for NonNegative {
    fn violation(v: f64) -> Option<&'static str> {
        (v < 0.0).then_some("must not be negative")
    }
}
impl Bound for UnitHalfOpen {
    fn violation(v: f64) -> Option<&'static str> {
        (!(0.0..1.0).contains(&v)).then_some("must lie in [0, 1) (0 ≤ value < 1)")
    }
}
impl Bound for UnitOpenClosed {
    fn violation(v: f64) -> Option<&'static str> {
        (!(v > 0.0 && v <= 1.0)).then_some("must lie in (0, 1] (0 < value ≤ 1)")
    }
}
impl Bound for UnitClosed {
    fn violation(v: f64) -> Option<&'static str> {
        (!(0.0..=1.0).contains(&v)).then_some("must lie in [0, 1]")
    }
}

/// A quantity of dimension `D` obeying `B`, in SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quantity<D, B = AnyValue> {
    pub si: f64,
    _m: PhantomData<(D, B)>,
}

impl<D, B> Quantity<D, B> {
    pub fn new(si: f64) -> Self {
        Self { si, _m: PhantomData }
    }
}

pub type LengthQ = Quantity<Length>;
pub type PositiveLength = Quantity<Length, Positive>;
pub type NonNegativeLength = Quantity<Length, NonNegative>;
pub type PositiveTime = Quantity<Time, Positive>;
pub type SpeedQ = Quantity<Speed>;
pub type PositiveSpeed = Quantity<Speed, Positive>;
pub type NonNegativeAcceleration = Quantity<Acceleration, NonNegative>;
pub type PositiveDensity = Quantity<Density, Positive>;
pub type PositiveMass = Quantity<Mass, Positive>;
pub type PositiveStiffness = Quantity<Stiffness, Positive>;
pub type NonNegativeStiffness = Quantity<Stiffness, NonNegative>;
pub type PositivePressure = Quantity<Pressure, Positive>;
pub type NonNegativePressure = Quantity<Pressure, NonNegative>;
pub type NonNegativeStiffnessPerArea = Quantity<StiffnessPerArea, NonNegative>;
pub type NonNegativeAngle = Quantity<Angle, NonNegative>;
pub type AngleQ = Quantity<Angle>;
pub type NonNegativeSpeed = Quantity<Speed, NonNegative>;
pub type AngularVelocityQ = Quantity<AngularVelocity>;
pub type PositiveTorque = Quantity<Torque, Positive>;
pub type PositiveForce = Quantity<Force, Positive>;

/// The `got …` part of a message for a non-string TOML value.
fn plain_number_hint(v: &dyn fmt::Display) -> String {
    format!("got {v} (a plain number: write it with a unit, as a string)")
}

struct QuantityVisitor<D, B>(PhantomData<(D, B)>);

impl<D: Dimension, B: Bound> QuantityVisitor<D, B> {
    fn number<E: de::Error>(&self, v: &dyn fmt::Display) -> Result<Quantity<D, B>, E> {
        Err(E::custom(format!("expected {}, {}", expectation::<D>(), plain_number_hint(v))))
    }
}

impl<'de, D: Dimension, B: Bound> Visitor<'de> for QuantityVisitor<D, B> {
    type Value = Quantity<D, B>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "{}", expectation::<D>())
    }

    fn visit_str<E: de::Error>(self, s: &str) -> Result<Self::Value, E> {
        let si = parse_quantity::<D>(s).map_err(E::custom)?;
        if let Some(rule) = B::violation(si) {
            return Err(E::custom(format!(
                "{rule}, such as \"{}\" (units: {}), got \"{s}\"",
                D::EXAMPLE,
                unit_list::<D>()
            )));
        }
        Ok(Quantity::new(si))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
        self.number(&v)
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
        self.number(&v)
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
        self.number(&v)
    }
}

impl<'de, D: Dimension, B: Bound> Deserialize<'de> for Quantity<D, B> {
    fn deserialize<De: Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
        d.deserialize_any(QuantityVisitor(PhantomData))
    }
}

/// A plain (dimensionless) number obeying `B`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Num<B = AnyValue> {
    pub value: f64,
    _m: PhantomData<B>,
}

impl<B> Num<B> {
    pub fn new(value: f64) -> Self {
        Self { value, _m: PhantomData }
    }
}

pub type PositiveNum = Num<Positive>;
pub type NonNegativeNum = Num<NonNegative>;
pub type Fraction = Num<UnitHalfOpen>;

struct NumVisitor<B>(PhantomData<B>);

impl<B: Bound> NumVisitor<B> {
    fn check<E: de::Error>(v: f64) -> Result<Num<B>, E> {
        if !v.is_finite() {
            return Err(E::custom(format!("expected a finite number, got {v}")));
        }
        match B::violation(v) {
            Some(rule) => Err(E::custom(format!("{rule}, got {v}"))),
            None => Ok(Num::new(v)),
        }
    }
}

impl<'de, B: Bound> Visitor<'de> for NumVisitor<B> {
    type Value = Num<B>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a plain number such as 0.5")
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
        Self::check(v as f64)
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
        Self::check(v as f64)
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
        Self::check(v)
    }

    fn visit_str<E: de::Error>(self, s: &str) -> Result<Self::Value, E> {
        Err(E::custom(format!("expected a plain number such as 0.5 (no unit, no quotes), got \"{s}\"")))
    }
}

impl<'de, B: Bound> Deserialize<'de> for Num<B> {
    fn deserialize<De: Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
        d.deserialize_any(NumVisitor(PhantomData))
    }
}

/// An integer in `LO..=HI` (dashpot mode, linear mode).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct IntIn<const LO: i64, const HI: i64>(pub i64);

struct IntVisitor<const LO: i64, const HI: i64>;

impl<const LO: i64, const HI: i64> IntVisitor<LO, HI> {
    fn allowed() -> String {
        (LO..=HI).map(|i| i.to_string()).collect::<Vec<_>>().join(", ")
    }
}

impl<'de, const LO: i64, const HI: i64> Visitor<'de> for IntVisitor<LO, HI> {
    type Value = IntIn<LO, HI>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "one of the integers {}", Self::allowed())
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
        if (LO..=HI).contains(&v) {
            Ok(IntIn(v))
        } else {
            Err(E::custom(format!("must be one of {}, got {v}", Self::allowed())))
        }
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
        match i64::try_from(v) {
            Ok(v) => self.visit_i64(v),
            Err(_) => Err(E::custom(format!("must be one of {}, got {v}", Self::allowed()))),
        }
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
        Err(E::custom(format!("must be one of the integers {}, got {v}", Self::allowed())))
    }

    fn visit_str<E: de::Error>(self, s: &str) -> Result<Self::Value, E> {
        Err(E::custom(format!("must be one of the integers {} (no quotes), got \"{s}\"", Self::allowed())))
    }
}

impl<'de, const LO: i64, const HI: i64> Deserialize<'de> for IntIn<LO, HI> {
    fn deserialize<De: Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
        d.deserialize_any(IntVisitor::<LO, HI>)
    }
}

/// A vector `["0 m", "0 m", "-1 mm"]` of three quantities, in SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vec3Q<D> {
    pub si: [f64; 3],
    _m: PhantomData<D>,
}

struct Vec3Visitor<D>(PhantomData<D>);

impl<'de, D: Dimension> Visitor<'de> for Vec3Visitor<D> {
    type Value = Vec3Q<D>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "three components [x, y, z], each {}", expectation::<D>())
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let mut v = [0.0; 3];
        let mut n = 0;
        while let Some(q) = seq.next_element::<Quantity<D>>()? {
            if n < 3 {
                v[n] = q.si;
            }
            n += 1;
        }
        if n != 3 {
            return Err(de::Error::custom(format!(
                "expected three components [x, y, z], each {}, got {n} component(s)",
                expectation::<D>()
            )));
        }
        Ok(Vec3Q { si: v, _m: PhantomData })
    }

    fn visit_str<E: de::Error>(self, s: &str) -> Result<Self::Value, E> {
        Err(E::custom(format!(
            "expected three components [x, y, z], each {}, such as [\"0 m\", \"0 m\", \"{}\"], got \"{s}\"",
            expectation::<D>(),
            D::EXAMPLE
        )))
    }
}

impl<'de, D: Dimension> Deserialize<'de> for Vec3Q<D> {
    fn deserialize<De: Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
        d.deserialize_any(Vec3Visitor(PhantomData))
    }
}

/// A direction `[x, y, z]` of plain numbers, normalised; must not be zero.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Direction(pub [f64; 3]);

struct DirectionVisitor;

impl<'de> Visitor<'de> for DirectionVisitor {
    type Value = Direction;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a direction of three plain numbers such as [0, 0, 1]")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let mut v = [0.0; 3];
        let mut n = 0;
        while let Some(x) = seq.next_element::<Num>()? {
            if n < 3 {
                v[n] = x.value;
            }
            n += 1;
        }
        if n != 3 {
            return Err(de::Error::custom(format!(
                "expected a direction of three plain numbers such as [0, 0, 1], got {n} components"
            )));
        }
        let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if !(len > 1e-12) {
            return Err(de::Error::custom("a direction must not be the zero vector, such as [0, 0, 1]"));
        }
        Ok(Direction([v[0] / len, v[1] / len, v[2] / len]))
    }
}

impl<'de> Deserialize<'de> for Direction {
    fn deserialize<De: Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
        d.deserialize_any(DirectionVisitor)
    }
}

/// Two positive lengths `["0.1 m", "0.2 m"]` (a rectangle's full sizes along u and v).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Size2(pub [f64; 2]);

struct Size2Visitor;

impl<'de> Visitor<'de> for Size2Visitor {
    type Value = Size2;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("two positive lengths such as [\"0.1 m\", \"0.2 m\"]")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let mut v = [0.0; 2];
        let mut n = 0;
        while let Some(q) = seq.next_element::<PositiveLength>()? {
            if n < 2 {
                v[n] = q.si;
            }
            n += 1;
        }
        if n != 2 {
            return Err(de::Error::custom(format!(
                "expected two positive lengths such as [\"0.1 m\", \"0.2 m\"], got {n} value(s)"
            )));
        }
        Ok(Size2(v))
    }
}

impl<'de> Deserialize<'de> for Size2 {
    fn deserialize<De: Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
        d.deserialize_any(Size2Visitor)
    }
}

/// Two quantities `["0.15 m", "0.55 m"]` (a point in the x–y plane), in SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vec2Q<D> {
    pub si: [f64; 2],
    _m: PhantomData<D>,
}

struct Vec2Visitor<D>(PhantomData<D>);

impl<'de, D: Dimension> Visitor<'de> for Vec2Visitor<D> {
    type Value = Vec2Q<D>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "two components [x, y], each {}", expectation::<D>())
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let mut v = [0.0; 2];
        let mut n = 0;
        while let Some(q) = seq.next_element::<Quantity<D>>()? {
            if n < 2 {
                v[n] = q.si;
            }
            n += 1;
        }
        if n != 2 {
            return Err(de::Error::custom(format!(
                "expected two components [x, y], each {}, got {n} component(s)",
                expectation::<D>()
            )));
        }
        Ok(Vec2Q { si: v, _m: PhantomData })
    }

    fn visit_str<E: de::Error>(self, s: &str) -> Result<Self::Value, E> {
        Err(E::custom(format!(
            "expected two components [x, y], each {}, such as [\"0 m\", \"{}\"], got \"{s}\"",
            expectation::<D>(),
            D::EXAMPLE
        )))
    }
}

impl<'de, D: Dimension> Deserialize<'de> for Vec2Q<D> {
    fn deserialize<De: Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
        d.deserialize_any(Vec2Visitor(PhantomData))
    }
}

/// The sense of a rotation: the integer 1 or −1.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sign(pub i8);

impl Sign {
    pub fn value(self) -> f64 {
        self.0 as f64
    }
}

struct SignVisitor;

impl<'de> Visitor<'de> for SignVisitor {
    type Value = Sign;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("1 or -1")
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Sign, E> {
        match v {
            1 => Ok(Sign(1)),
            -1 => Ok(Sign(-1)),
            _ => Err(E::custom(format!("must be 1 or -1 (the sense of the rotation), got {v}"))),
        }
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Sign, E> {
        if v == 1 {
            Ok(Sign(1))
        } else {
            Err(E::custom(format!("must be 1 or -1 (the sense of the rotation), got {v}")))
        }
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Sign, E> {
        Err(E::custom(format!("must be the integer 1 or -1 (the sense of the rotation), got {v}")))
    }

    fn visit_str<E: de::Error>(self, s: &str) -> Result<Sign, E> {
        Err(E::custom(format!("must be the integer 1 or -1 (no quotes), got \"{s}\"")))
    }
}

impl<'de> Deserialize<'de> for Sign {
    fn deserialize<De: Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
        d.deserialize_any(SignVisitor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * b.abs().max(1e-300)
    }

    #[test]
    fn parses_with_and_without_space() {
        assert!(close(parse_quantity::<Length>("10 mm").unwrap(), 0.01));
        assert!(close(parse_quantity::<Length>("10mm").unwrap(), 0.01));
        assert!(close(parse_quantity::<Time>("1e-5 s").unwrap(), 1e-5));
        assert!(close(parse_quantity::<Time>("1e-5s").unwrap(), 1e-5));
        assert!(close(parse_quantity::<Length>("-3 cm").unwrap(), -0.03));
        assert!(close(parse_quantity::<Length>("  0.5   m ").unwrap(), 0.5));
    }

    #[test]
    fn half_open_bound() {
        assert_eq!(UnitHalfOpen::violation(0.0), None);
        assert_eq!(UnitHalfOpen::violation(0.99), None);
        assert!(UnitHalfOpen::violation(1.0).is_some());
        assert!(UnitHalfOpen::violation(-0.1).is_some());
    }
}
