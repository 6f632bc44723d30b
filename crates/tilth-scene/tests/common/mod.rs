//! A small valid scenario shared by the tests; tests edit it by text replacement.
#![allow(dead_code)]

/// Line numbers below are those of this text (line 1 is `[simulation]`).
pub const BASE: &str = r#"[simulation]
seed = 7
timestep = "1e-4 s"

[[material]]
name = "soil"
density = "2650 kg/m3"
damp = 0.7

[[material]]
name = "steel"

[[contact]]
materials = ["soil", "soil"]
model = "linear"
kn = "1e4 N/m"
ks = "1e4 N/m"
fric = 0.5

[[contact]]
materials = ["soil", "steel"]
model = "linear"
kn = "1e5 N/m"
ks = "5e4 N/m"
fric = 0.3

[[wall]]
name = "bin"
material = "steel"
type = "box"
min = ["0 m", "0 m", "0 m"]
max = ["0.1 m", "0.1 m", "0.2 m"]
open_top = true

[[spheres]]
material = "soil"
radius = "5 mm"
arrangement = "lattice"
min = ["0 m", "0 m", "0 m"]
max = ["0.1 m", "0.1 m", "0.1 m"]
count = 50

[[stage]]
name = "settle"
duration = "0.01 s"
"#;

/// `BASE` with `from` replaced by `to` (which must occur exactly once).
pub fn edit(from: &str, to: &str) -> String {
    assert_eq!(BASE.matches(from).count(), 1, "edit target {from:?} must occur once");
    BASE.replacen(from, to, 1)
}

/// The error message of parsing `text` as `test.toml`.
pub fn error_of(text: &str) -> String {
    match tilth_scene::parse(text, "test.toml") {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e.to_string(),
    }
}
