//! Quantities: values in SI and the messages for wrong input.

use serde::Deserialize;
use std::f64::consts::PI;
use tilth_scene::units::*;

fn close(a: f64, b: f64) {
    assert!((a - b).abs() <= 1e-12 * b.abs(), "{a} != {b}");
}

#[test]
fn converts_to_si() {
    close(parse_quantity::<Length>("10 mm").unwrap(), 0.01);
    close(parse_quantity::<Length>("2.5 cm").unwrap(), 0.025);
    close(parse_quantity::<Length>("3 um").unwrap(), 3e-6);
    close(parse_quantity::<Length>("1.2 km").unwrap(), 1200.0);
    close(parse_quantity::<Speed>("8 km/h").unwrap(), 2.222_222_222_222_222);
    close(parse_quantity::<Speed>("40 mm/s").unwrap(), 0.04);
    close(parse_quantity::<Angle>("20 deg").unwrap(), 0.349_065_850_398_865_9);
    close(parse_quantity::<Angle>("0.5 rad").unwrap(), 0.5);
    close(parse_quantity::<Density>("2650 kg/m3").unwrap(), 2650.0);
    close(parse_quantity::<Density>("2.65 g/cm3").unwrap(), 2650.0);
    close(parse_quantity::<Density>("2.65 Mg/m3").unwrap(), 2650.0);
    close(parse_quantity::<StiffnessPerArea>("4.95e7 Pa/m").unwrap(), 4.95e7);
    close(parse_quantity::<StiffnessPerArea>("49.5 MPa/m").unwrap(), 4.95e7);
    close(parse_quantity::<AngularVelocity>("70 rpm").unwrap(), 70.0 * 2.0 * PI / 60.0);
    close(parse_quantity::<AngularVelocity>("180 deg/s").unwrap(), PI);
    close(parse_quantity::<Time>("1e-5 s").unwrap(), 1e-5);
    close(parse_quantity::<Time>("20 ms").unwrap(), 0.02);
    close(parse_quantity::<Acceleration>("9.81 m/s2").unwrap(), 9.81);
    close(parse_quantity::<Acceleration>("9.81 m/s^2").unwrap(), 9.81);
    close(parse_quantity::<Stiffness>("1e5 N/m").unwrap(), 1e5);
    close(parse_quantity::<Stiffness>("8.73 kN/m").unwrap(), 8730.0);
    close(parse_quantity::<Pressure>("3.82e4 Pa").unwrap(), 3.82e4);
    close(parse_quantity::<Pressure>("25 MPa").unwrap(), 2.5e7);
    close(parse_quantity::<Force>("2 kN").unwrap(), 2000.0);
    close(parse_quantity::<Mass>("500 g").unwrap(), 0.5);
    close(parse_quantity::<Length>("-3 mm").unwrap(), -0.003);
}

#[test]
fn wrong_unit_names_value_and_allowed_units() {
    assert_eq!(
        parse_quantity::<Length>("10 kg").unwrap_err(),
        "expected a length such as \"10 mm\" (units: m, cm, mm, um, km), got \"10 kg\""
    );
    assert_eq!(
        parse_quantity::<Stiffness>("1e5 N").unwrap_err(),
        "expected a stiffness such as \"1e5 N/m\" (units: N/m, kN/m, MN/m), got \"1e5 N\""
    );
    // no unit, a bad number, nothing at all
    assert!(parse_quantity::<Length>("10").unwrap_err().contains("got \"10\""));
    assert!(parse_quantity::<Length>("ten mm").unwrap_err().contains("got \"ten mm\""));
    assert!(parse_quantity::<Length>("").is_err());
    assert!(parse_quantity::<Length>("1e400 m").is_err(), "an infinite number is refused");
}

#[derive(Debug, Deserialize)]
struct One {
    radius: PositiveLength,
}

#[derive(Debug, Deserialize)]
struct Damped {
    damp: Fraction,
}

#[test]
fn bare_number_for_a_length_is_an_error() {
    let e = toml::from_str::<One>("radius = 5").unwrap_err();
    assert_eq!(
        e.message(),
        "expected a length such as \"10 mm\" (units: m, cm, mm, um, km), got 5 (a plain number: write it with a unit, as a string)"
    );
    assert_eq!(e.span(), Some(9..10));
    let ok: One = toml::from_str("radius = \"5 mm\"").unwrap();
    close(ok.radius.si, 0.005);
}

#[test]
fn range_rules_are_checked_while_deserializing() {
    let e = toml::from_str::<One>("radius = \"-5 mm\"").unwrap_err();
    assert!(e.message().starts_with("must be positive"), "{}", e.message());
    assert!(e.message().ends_with("got \"-5 mm\""), "{}", e.message());
    assert!(toml::from_str::<One>("radius = \"0 m\"").is_err());
    assert_eq!(toml::from_str::<Damped>("damp = 0.7").unwrap().damp.value, 0.7);
    assert!(toml::from_str::<Damped>("damp = 1.0").unwrap_err().message().contains("must lie in [0, 1)"));
    assert!(toml::from_str::<Damped>("damp = -0.1").is_err());
    assert!(toml::from_str::<Damped>("damp = \"0.5\"").unwrap_err().message().contains("plain number"));
}

#[derive(Debug, Deserialize)]
struct Vecs {
    v: Vec3Q<Length>,
    n: Direction,
}

#[test]
fn vectors_and_directions() {
    let x: Vecs = toml::from_str("v = [\"0 m\", \"1 cm\", \"-1 mm\"]\nn = [0, 3, 4]").unwrap();
    assert_eq!(x.v.si, [0.0, 0.01, -0.001]);
    close(x.n.0[1], 0.6);
    close(x.n.0[2], 0.8);
    let e = toml::from_str::<Vecs>("v = [\"0 m\", \"1 cm\"]\nn = [0, 0, 1]").unwrap_err();
    assert!(e.message().contains("three components"), "{}", e.message());
    let e = toml::from_str::<Vecs>("v = [\"0 m\", \"0 m\", \"0 m\"]\nn = [0, 0, 0]").unwrap_err();
    assert!(e.message().contains("zero vector"), "{}", e.message());
}
