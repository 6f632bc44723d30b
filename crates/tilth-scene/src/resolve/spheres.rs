//! `[[spheres]]`: sphere generators (radius rule, lattice or random arrangement, region).

use super::material_id;
use crate::resolve::{Ctx, R};
use crate::scenario::*;
use crate::schema::*;

impl Ctx<'_> {
    pub(super) fn spheres(&self, raw: &[RawSpheres], materials: &[MaterialDef]) -> R<Vec<SphereGen>> {
        let names: Vec<&str> = materials.iter().map(|m| m.name.as_str()).collect();
        let mut out = Vec::new();
        for (i, g) in raw.iter().enumerate() {
            let key = |k: &str| format!("spheres[{i}].{k}");
            let Some(mat) = materials.iter().find(|m| &m.name == g.material.get_ref()) else {
                return Err(self.unknown_material(&g.material, key("material"), &names));
            };
            if mat.density.is_none() {
                return Err(self.at(
                    g.material.span(),
                    key("material"),
                    format!(
                        "material '{}' (line {}) has no density; spheres need one: add density = \"2650 kg/m3\" (or similar) to it",
                        mat.name, mat.line
                    ),
                ));
            }
            let radius = match (&g.radius, &g.radius_min, &g.radius_max) {
                (Some(r), None, None) => RadiusDef::Fixed { radius: r.get_ref().si },
                (Some(_), Some(s), _) | (Some(_), _, Some(s)) => {
                    return Err(self.at(
                        s.span(),
                        key(if g.radius_min.is_some() { "radius_min" } else { "radius_max" }),
                        "give either radius, or radius_min and radius_max, not both",
                    ))
                }
                (None, Some(lo), Some(hi)) => {
                    if lo.get_ref().si > hi.get_ref().si {
                        return Err(self.at(
                            hi.span(),
                            key("radius_max"),
                            "radius_max must not be below radius_min",
                        ));
                    }
                    RadiusDef::Uniform { min: lo.get_ref().si, max: hi.get_ref().si }
                }
                (None, Some(s), None) => {
                    return Err(self.at(
                        s.span(),
                        key("radius_min"),
                        "radius_max is missing: give both, or radius",
                    ))
                }
                (None, None, Some(s)) => {
                    return Err(self.at(
                        s.span(),
                        key("radius_max"),
                        "radius_min is missing: give both, or radius",
                    ))
                }
                (None, None, None) => {
                    return Err(self.near(
                        g.material.span(),
                        format!("spheres[{i}]"),
                        "no radius given: set radius = \"5 mm\" (or radius_min and radius_max)",
                    ))
                }
            };
            let r_max = radius.max();
            let (lo, hi) = (g.min.get_ref().si, g.max.get_ref().si);
            if let Some(axis) = (0..3).find(|&a| !(hi[a] - lo[a] >= 2.0 * r_max)) {
                return Err(self.at(
                    g.max.span(),
                    key("max"),
                    format!(
                        "the region is too small along {}: max − min must be at least one diameter ({} m) \
                         since centres stay one radius inside",
                        ["x", "y", "z"][axis],
                        2.0 * r_max
                    ),
                ));
            }
            if let Some(c) = &g.count {
                if *c.get_ref() == 0 {
                    return Err(self.at(c.span(), key("count"), "count must be at least 1"));
                }
            }
            let arrangement = match *g.arrangement.get_ref() {
                RawArrangement::Random => {
                    for (k, span) in [
                        ("spacing", g.spacing.as_ref().map(|s| s.span())),
                        ("jitter", g.jitter.as_ref().map(|s| s.span())),
                    ] {
                        if let Some(span) = span {
                            return Err(self.at(
                                span,
                                key(k),
                                format!("'{k}' only applies to arrangement = \"lattice\""),
                            ));
                        }
                    }
                    let Some(count) = &g.count else {
                        return Err(self.at(
                            g.arrangement.span(),
                            key("arrangement"),
                            "arrangement \"random\" needs count = <number of spheres>",
                        ));
                    };
                    ArrangementDef::Random { count: *count.get_ref() }
                }
                RawArrangement::Lattice => {
                    let spacing = match &g.spacing {
                        Some(s) => {
                            let s_si = s.get_ref().si;
                            if s_si < 2.0 * r_max {
                                return Err(self.at(
                                    s.span(),
                                    key("spacing"),
                                    format!(
                                        "spacing must be at least one diameter ({} m), or the spheres overlap",
                                        2.0 * r_max
                                    ),
                                ));
                            }
                            s_si
                        }
                        None => 2.0 * r_max * 1.02,
                    };
                    ArrangementDef::Lattice {
                        spacing,
                        jitter: g.jitter.as_ref().map(|j| j.get_ref().value).unwrap_or(0.0),
                        count: g.count.as_ref().map(|c| *c.get_ref()),
                    }
                }
            };
            let zone = match &g.zone {
                None => None,
                Some(z) => {
                    Some(self.sphere_zone(i, g, z.get_ref(), z.span(), &radius, &arrangement, lo, hi)?)
                }
            };
            out.push(SphereGen {
                material_id: material_id(&names, &mat.name),
                material: mat.name.clone(),
                radius,
                arrangement,
                min: lo,
                max: hi,
                velocity: g.velocity.map(|v| v.si).unwrap_or([0.0; 3]),
                cylinder: match &g.region {
                    None => false,
                    Some(r) if r.get_ref().trim() == "box" => false,
                    Some(r) if r.get_ref().trim() == "cylinder" => true,
                    Some(r) => return Err(self.at(
                        r.span(),
                        format!("spheres[{i}].region"),
                        "unknown region; allowed: \"box\" (the min–max box) or \"cylinder\" (the vertical \
                             cylinder inscribed in it)",
                    )),
                },
                zone,
                line: self.line(&g.material.span()),
            });
        }
        Ok(out)
    }

    /// `spheres[i].zone`: a box of finer spheres inside a lattice generator's region.
    #[allow(clippy::too_many_arguments)]
    fn sphere_zone(
        &self,
        i: usize,
        g: &RawSpheres,
        z: &RawSphereZone,
        span: std::ops::Range<usize>,
        radius: &RadiusDef,
        arrangement: &ArrangementDef,
        lo: [f64; 3],
        hi: [f64; 3],
    ) -> R<SphereZone> {
        let key = |k: &str| format!("spheres[{i}].zone{k}");
        let ArrangementDef::Lattice { count, .. } = arrangement else {
            return Err(self.near(
                span,
                key(""),
                "a zone needs arrangement = \"lattice\" (the lattice fills the region; a random \
                 count would not say how many spheres go into the zone)",
            ));
        };
        if count.is_some() {
            let c = g.count.as_ref().expect("count given");
            return Err(self.at(
                c.span(),
                format!("spheres[{i}].count"),
                "count does not apply with a zone: the lattice fills the whole region (leave count out)",
            ));
        }
        if g.region.as_ref().is_some_and(|r| r.get_ref().trim() == "cylinder") {
            let r = g.region.as_ref().expect("region given");
            return Err(self.at(
                r.span(),
                format!("spheres[{i}].region"),
                "a zone needs region = \"box\" (the default)",
            ));
        }
        let RadiusDef::Fixed { radius: coarse } = *radius else {
            return Err(self.near(
                span,
                key(""),
                "a zone needs a fixed radius for the coarse spheres: radius = \"10 mm\", not radius_min/radius_max",
            ));
        };
        let fine = z.radius.get_ref().si;
        if !(fine < coarse) {
            return Err(self.at(
                z.radius.span(),
                key(".radius"),
                format!(
                    "the zone's radius must be smaller than the generator's radius ({coarse} m); \
                     allowed: a positive length below it, such as \"5 mm\" for \"10 mm\""
                ),
            ));
        }
        let (zlo, zhi) = (z.min.get_ref().si, z.max.get_ref().si);
        let axes = ["x", "y", "z"];
        for a in 0..3 {
            if zlo[a] < lo[a] - 1e-12 {
                return Err(self.at(
                    z.min.span(),
                    key(".min"),
                    format!(
                        "the zone must lie inside the region: min {} = {} m is below the region's min {} = {} m",
                        axes[a], zlo[a], axes[a], lo[a]
                    ),
                ));
            }
            if zhi[a] > hi[a] + 1e-12 {
                return Err(self.at(
                    z.max.span(),
                    key(".max"),
                    format!(
                        "the zone must lie inside the region: max {} = {} m is above the region's max {} = {} m",
                        axes[a], zhi[a], axes[a], hi[a]
                    ),
                ));
            }
            if !(zhi[a] - zlo[a] >= 2.0 * fine) {
                return Err(self.at(
                    z.max.span(),
                    key(".max"),
                    format!(
                        "the zone is too small along {}: max − min must be at least one fine diameter ({} m)",
                        axes[a],
                        2.0 * fine
                    ),
                ));
            }
        }
        Ok(SphereZone { min: zlo, max: zhi, radius: fine, spacing: 2.0 * fine * 1.02 })
    }
}
