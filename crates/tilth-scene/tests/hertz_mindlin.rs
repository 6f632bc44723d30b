//! Selecting Hertz–Mindlin per contact pair in a scenario, with strict keys.

mod common;
use common::{edit, error_of};
use tilth_engine::{ContactLaw, HertzMindlinParams};
use tilth_scene::{build_world, parse};

const HERTZ: &str =
    "model = \"hertz_mindlin\"\nshear_modulus = \"10 MPa\"\npoisson = 0.3\nrestitution = 0.5\nfric = 0.5";
const SOIL_SOIL: &str = "model = \"linear\"\nkn = \"1e4 N/m\"\nks = \"1e4 N/m\"\nfric = 0.5";

#[test]
fn a_pair_selects_hertz_mindlin_and_the_others_keep_linear() {
    let text = edit(SOIL_SOIL, HERTZ);
    let w = build_world(&parse(&text, "test.toml").unwrap()).unwrap();
    let t = &w.materials;
    let (soil, steel) = (t.id("soil").unwrap(), t.id("steel").unwrap());
    let want = HertzMindlinParams { shear_modulus: 1e7, poisson: 0.3, restitution: 0.5, fric: 0.5 };
    assert_eq!(t.model(t.model_index(soil, soil).unwrap()).law, ContactLaw::HertzMindlin(want));
    assert!(t.model(t.model_index(soil, steel).unwrap()).linear().is_some());
}

#[test]
fn linear_keys_on_a_hertz_contact_are_rejected_with_their_line() {
    let e = error_of(&edit(SOIL_SOIL, &format!("{HERTZ}\nkn = \"1e4 N/m\"")));
    assert!(e.contains("test.toml:") && e.contains("contact[0].kn") && e.contains("hertz_mindlin"), "{e}");
    let e = error_of(&edit(SOIL_SOIL, &format!("{HERTZ}\ndp_nratio = 0.2")));
    assert!(e.contains("contact[0].dp_nratio"), "{e}");
}

#[test]
fn hertz_keys_on_a_linear_contact_are_rejected() {
    let e = error_of(&edit(SOIL_SOIL, &format!("{SOIL_SOIL}\npoisson = 0.3")));
    assert!(e.contains("contact[0].poisson") && e.contains("hertz_mindlin"), "{e}");
}

#[test]
fn missing_and_out_of_range_values_are_named() {
    let e = error_of(&edit(SOIL_SOIL, &HERTZ.replace("restitution = 0.5\n", "")));
    assert!(e.contains("contact[0].restitution") && e.contains("needs"), "{e}");
    let e = error_of(&edit(SOIL_SOIL, &HERTZ.replace("poisson = 0.3", "poisson = 0.6")));
    assert!(e.contains("contact[0].poisson") && e.contains("(−1, 0.5)"), "{e}");
    let e = error_of(&edit(SOIL_SOIL, &HERTZ.replace("restitution = 0.5", "restitution = 0")));
    assert!(e.contains("restitution"), "{e}");
}
