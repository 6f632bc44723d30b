//! Chapter 6 scenario features: the printed Eq. 6.3 form, the subsoiler's depth check,
//! the vane with translate-then-spin motion phases and its bed-depth check.

mod common;
use common::{edit, error_of, BASE};
use tilth_engine::{DVec3, LinearStiffness};
use tilth_scene::{build_world, parse, run_stage};

#[test]
fn the_printed_eq_6_3_form_is_selected_per_contact() {
    let text = edit(
        "kn = \"1e4 N/m\"\nks = \"1e4 N/m\"",
        "emod = \"5.692e7 Pa\"\nkratio = 2.0\ndeformability = \"eq6.3\"",
    );
    let s = parse(&text, "test.toml").unwrap();
    let w = build_world(&s).unwrap();
    let soil = w.materials.id("soil").unwrap();
    let m = w.materials.model(w.materials.model_index(soil, soil).unwrap());
    assert_eq!(
        m.linear().unwrap().stiffness,
        LinearStiffness::DeformabilityEq63 { emod: 5.692e7, kratio: 2.0 }
    );
    // 10 mm spheres: K_n = 2 · 0.01 m · 5.692e7 Pa = 1.1384e6 N/m, K_s = K_n / 2
    let (kn, ks) = m.linear().unwrap().stiffness_for(0.005, 0.005);
    assert!((kn - 1.1384e6).abs() < 1e-6 && (ks - 5.692e5).abs() < 1e-6, "{kn} {ks}");
    let pfc = edit("kn = \"1e4 N/m\"\nks = \"1e4 N/m\"", "emod = \"5.692e7 Pa\"\ndeformability = \"pfc\"");
    let w = build_world(&parse(&pfc, "test.toml").unwrap()).unwrap();
    let m = w.materials.model(w.materials.model_index(soil, soil).unwrap());
    assert!((m.linear().unwrap().stiffness_for(0.005, 0.005).0 - 4.4705e5).abs() < 5.0);

    let e = error_of(&edit(
        "kn = \"1e4 N/m\"\nks = \"1e4 N/m\"",
        "emod = \"5.692e7 Pa\"\ndeformability = \"printed\"",
    ));
    assert!(
        e.starts_with("test.toml:") && e.contains("contact[0].deformability") && e.contains("\"eq6.3\""),
        "{e}"
    );
    let e = error_of(&edit(
        "kn = \"1e4 N/m\"\nks = \"1e4 N/m\"",
        "kn = \"1e4 N/m\"\nks = \"1e4 N/m\"\ndeformability = \"eq6.3\"",
    ));
    assert!(e.contains("contact[0].deformability") && e.contains("only with emod"), "{e}");
}

fn subsoiler(depth: &str) -> String {
    edit(
        "[[spheres]]",
        &format!(
            "[[tool]]\nname = \"sub\"\nmaterial = \"steel\"\ntype = \"subsoiler\"\nsoil_surface = \"100 mm\"\n\
             depth = \"{depth}\"\nstart = [\"0.05 m\", \"0.05 m\"]\nspeed = \"2 km/h\"\n\n[[spheres]]"
        ),
    )
}

#[test]
fn a_subsoiler_deeper_than_the_bin_is_refused() {
    let s = parse(&subsoiler("60 mm"), "test.toml").unwrap();
    let t = &s.tools[0];
    // the tip (origin) at surface − depth, travelling at 2 km/h along +x
    assert!((t.translation[2] - 0.04).abs() < 1e-12 && (t.velocity[0] - 2.0 / 3.6).abs() < 1e-12);
    let e = error_of(&subsoiler("120 mm"));
    assert!(
        e.starts_with("test.toml:") && e.contains("tool[0].depth") && e.contains("deeper than the bin"),
        "{e}"
    );
    let e = error_of(&subsoiler("0 mm"));
    assert!(e.contains("tool[0].depth") && e.contains("positive"), "{e}");
}

/// A vane over the 50-sphere bed: pushed down at 1 m/s until its top is at the measured
/// surface, then spun at 60 rpm about +z without translating.
fn vane(height: &str) -> String {
    let t = BASE.replace("timestep = \"1e-4 s\"", "timestep = \"2e-5 s\"").replace(
        "[[spheres]]",
        &format!(
            "[[tool]]\nname = \"vane\"\nmaterial = \"steel\"\ntype = \"vane\"\nblade_height = \"{height}\"\n\
             position = [\"0.05 m\", \"0.05 m\", \"0.04 m\"]\nmotion = [\n\
             {{ stage = \"insert\", velocity = [\"0 m/s\", \"0 m/s\", \"-1 m/s\"], until = \"top_at_surface\" }},\n\
             {{ stage = \"turn\", spin = \"60 rpm\" }},\n]\n\n[[spheres]]"
        ),
    );
    format!("{t}\n[[stage]]\nname = \"insert\"\nduration = \"0.04 s\"\n\n[[stage]]\nname = \"turn\"\nsteps = 10\n")
}

#[test]
fn a_vane_is_pushed_to_the_surface_then_turned() {
    let s = parse(&vane("4 mm"), "test.toml").unwrap();
    let t = &s.tools[0];
    assert_eq!((t.stage.as_str(), t.motion.len()), ("insert", 2));
    let mut w = build_world(&s).unwrap();
    run_stage(&mut w, &s, 0, &mut |_, _| {}).unwrap();
    let surface = tilth_scene::bed_surface(&w).unwrap();
    run_stage(&mut w, &s, 1, &mut |_, _| {}).unwrap();
    let k = t.wall_index;
    // stopped with the top (the origin) at the surface, within one step of 1 m/s travel
    let top = w.walls[k].center_of_rotation.z;
    assert!(top <= surface && top > surface - 1.0 * 2e-5 - 1e-12, "top {top} vs surface {surface}");
    assert_eq!(w.walls[k].velocity, DVec3::ZERO);
    run_stage(&mut w, &s, 2, &mut |_, _| {}).unwrap();
    assert_eq!(w.walls[k].velocity, DVec3::ZERO);
    assert!((w.walls[k].spin - DVec3::Z * std::f64::consts::TAU).length() < 1e-12, "{}", w.walls[k].spin);
    // a spin without an axis, speed with motion, and an unknown stop are refused
    let e = error_of(
        &vane("4 mm").replace("{ stage = \"turn\", spin", "{ stage = \"turn\", until = \"floor\", spin"),
    );
    assert!(e.contains("tool[0].motion[1].until") && e.contains("top_at_surface"), "{e}");
    let e = error_of(&vane("4 mm").replace("type = \"vane\"", "type = \"vane\"\nspeed = \"1 m/s\""));
    assert!(e.contains("tool[0].speed") && e.contains("motion"), "{e}");
}

#[test]
fn a_vane_longer_than_the_bed_is_deep_is_refused() {
    let s = parse(&vane("29 mm"), "test.toml").unwrap();
    let mut w = build_world(&s).unwrap();
    run_stage(&mut w, &s, 0, &mut |_, _| {}).unwrap();
    let e = run_stage(&mut w, &s, 1, &mut |_, _| {}).unwrap_err().to_string();
    assert!(e.contains("tool[0].blade_height") && e.contains("29.0 mm tall but the bed is only"), "{e}");
}

/// A bonded-soil scenario whose bin is the settled bed: `bonds_in_bin` puts the bond
/// installation into the bin stage as well.
fn bonded(pb_ten: &str, bonds_in_bin: bool) -> String {
    let install = if bonds_in_bin { "install_bonds = { gap = \"0.1 mm\" }\n" } else { "" };
    BASE.replace(
        "model = \"linear\"\nkn = \"1e4 N/m\"\nks = \"1e4 N/m\"\nfric = 0.5",
        &format!(
            "model = \"linearpbond\"\nkn = \"1e4 N/m\"\nks = \"1e4 N/m\"\nfric = 0.5\npb_kn = \"1e8 Pa/m\"\n\
             pb_ks = \"1e8 Pa/m\"\npb_ten = \"{pb_ten}\"\npb_coh = \"{pb_ten}\""
        ),
    )
    .replace(
        "name = \"settle\"\nduration = \"0.01 s\"",
        &format!(
            "name = \"settle\"\nbin = true\n{install}duration = \"0.01 s\"\n\n[[stage]]\nname = \"bond\"\n\
             install_bonds = {{ gap = \"0.1 mm\" }}\nduration = \"0.01 s\""
        ),
    )
}

#[test]
fn a_bin_without_bonds_serves_every_bond_strength() {
    let hash = |t: &str, b: bool| parse(&bonded(t, b), "test.toml").unwrap().bin_hash().unwrap();
    // bonds installed after the bin stages: σ does not change the bin (one bin per σ sweep)
    assert_eq!(hash("1e5 Pa", false), hash("2e5 Pa", false));
    // bonds installed in a bin stage: σ is part of the bin
    assert_ne!(hash("1e5 Pa", true), hash("2e5 Pa", true));
    // anything else of the contact still is
    let stiffer = bonded("1e5 Pa", false).replacen("kn = \"1e4 N/m\"", "kn = \"2e4 N/m\"", 1);
    assert_ne!(parse(&stiffer, "test.toml").unwrap().bin_hash().unwrap(), hash("1e5 Pa", false));
}

/// The fork key (`tilth run --from`): the stages before the fork point decide it, not the
/// later ones, the tools' motion in them, or bond parameters before any bond exists.
#[test]
fn a_fork_key_holds_what_the_earlier_stages_depend_on() {
    let key = |t: &str, n: usize| parse(t, "test.toml").unwrap().fork_key(n);
    // the vane's spin in "turn" (stage 2) and that stage's length: not before stage 2
    let v = vane("4 mm");
    let faster = v.replace("spin = \"60 rpm\"", "spin = \"5 rpm\"").replace("steps = 10", "steps = 20");
    assert_eq!(key(&v, 2), key(&faster, 2));
    assert_ne!(key(&v, 3), key(&faster, 3));
    // the insertion speed is used in stage 1
    let slower = v.replace("\"-1 m/s\"", "\"-0.5 m/s\"");
    assert_eq!(key(&v, 1), key(&slower, 1));
    assert_ne!(key(&v, 2), key(&slower, 2));
    // σ before the bond stage (index 1) installs bonds: free; after it, or with bonds made in
    // the settle stage: part of the key
    assert_eq!(key(&bonded("1e5 Pa", false), 1), key(&bonded("2e5 Pa", false), 1));
    assert_ne!(key(&bonded("1e5 Pa", false), 2), key(&bonded("2e5 Pa", false), 2));
    assert_ne!(key(&bonded("1e5 Pa", true), 1), key(&bonded("2e5 Pa", true), 1));
    // a run's name is no part of it, a contact's stiffness is
    let renamed = bonded("1e5 Pa", false).replacen("[simulation]\n", "[simulation]\nname = \"renamed\"\n", 1);
    assert_eq!(key(&bonded("1e5 Pa", false), 1), key(&renamed, 1));
    let stiffer = bonded("1e5 Pa", false).replacen("kn = \"1e4 N/m\"", "kn = \"2e4 N/m\"", 1);
    assert_ne!(key(&bonded("1e5 Pa", false), 1), key(&stiffer, 1));
}

/// The calibrated-parameters file round trip: a layered scenario's contacts take σ = τ from
/// the file by reference (`pb_from`), one layer's value or the mean of several, arithmetic
/// or weighted by thickness, relative to the scenario's folder.
#[test]
fn bond_strength_from_the_calibrated_parameters_file() {
    let dir = std::env::temp_dir().join(format!("tilth-scene-pb-from-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("cal.toml"),
        "[[layer]]\nname = \"L1\"\ndepth = [\"0 mm\", \"50 mm\"]\nsigma = \"1.2e5 Pa\"\nre_pct = 1.5\n\n\
         [[layer]]\nname = \"L2\"\ndepth = [\"50 mm\", \"200 mm\"]\nsigma = \"1.6e5 Pa\"\nre_pct = 2.0\n",
    )
    .unwrap();
    let with = |from: &str| {
        BASE.replace(
            "model = \"linear\"\nkn = \"1e4 N/m\"\nks = \"1e4 N/m\"\nfric = 0.5",
            &format!(
                "model = \"linearpbond\"\nkn = \"1e4 N/m\"\nks = \"1e4 N/m\"\nfric = 0.5\npb_kn = \"1e8 Pa/m\"\n\
                 pb_ks = \"1e8 Pa/m\"\n{from}"
            ),
        )
    };
    let scenario = dir.join("layered.toml");
    let file = scenario.to_str().unwrap();
    let sigma = |from: &str| {
        let s = parse(&with(from), file).unwrap();
        let b = s.contacts[0].bond.as_ref().unwrap();
        assert_eq!(b.pb_ten, b.pb_coh, "σ = τ");
        b.pb_ten
    };
    assert_eq!(sigma("pb_from = { file = \"cal.toml\", layers = [\"L2\"] }"), 1.6e5);
    assert!((sigma("pb_from = { file = \"cal.toml\", layers = [\"L1\", \"L2\"] }") - 1.4e5).abs() < 1e-9);
    // weighted by thickness: (50 × 1.2e5 + 150 × 1.6e5) / 200 = 1.5e5
    let w = sigma("pb_from = { file = \"cal.toml\", layers = [\"L1\", \"L2\"], weighted = true }");
    assert!((w - 1.5e5).abs() < 1e-9, "{w}");
    // the file's value is what the bond gets: change it, and the scenario follows
    std::fs::write(dir.join("cal.toml"), "[[layer]]\nname = \"L2\"\nsigma = \"0.9e5 Pa\"\n").unwrap();
    assert_eq!(sigma("pb_from = { file = \"cal.toml\", layers = [\"L2\"] }"), 0.9e5);
    let error = |from: &str| match parse(&with(from), file) {
        Ok(_) => panic!("expected an error for {from}"),
        Err(e) => e.to_string(),
    };
    let e = error("pb_from = { file = \"cal.toml\", layers = [\"L9\"] }");
    assert!(
        e.contains("contact[0].pb_from") && e.contains("no [[layer]] named \"L9\"") && e.contains("L2"),
        "{e}"
    );
    let e = error("pb_from = { file = \"cal.toml\", layers = [\"L2\"] }\npb_ten = \"1e5 Pa\"");
    assert!(e.contains("contact[0].pb_from") && e.contains("leave out pb_ten and pb_coh"), "{e}");
    let e = error("pb_from = { file = \"missing.toml\", layers = [\"L2\"] }");
    assert!(e.contains("contact[0].pb_from") && e.contains("cannot read"), "{e}");
    let e = error("pb_from = { file = \"cal.toml\", layers = [\"L2\"], weighted = true }");
    assert!(e.contains("needs depth = [from, to]"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `fix_outside` holds the soil spheres whose centre lies farther than the radius from the
/// vertical axis through the centre: they stay put (velocity and spin zero) while the
/// others fall; an unknown material is refused with the key.
#[test]
fn fix_outside_holds_the_spheres_beyond_the_radius() {
    let text = edit(
        "[[stage]]\nname = \"settle\"\nduration = \"0.01 s\"",
        "[[stage]]\nname = \"settle\"\nduration = \"0.01 s\"\n\
         fix_outside = { material = \"soil\", radius = \"30 mm\", center = [\"0.05 m\", \"0.05 m\"] }",
    )
    .replace("timestep = \"1e-4 s\"", "timestep = \"1e-4 s\"\ngravity = \"9.81 m/s2\"");
    let s = parse(&text, "test.toml").unwrap();
    let mut w = build_world(&s).unwrap();
    let before: Vec<DVec3> = w.spheres.position.clone();
    let outside: Vec<bool> = before.iter().map(|p| (p.x - 0.05).hypot(p.y - 0.05) > 0.03).collect();
    let n_out = outside.iter().filter(|&&o| o).count();
    assert!(n_out > 0 && n_out < before.len(), "{n_out} of {}", before.len());
    let r = run_stage(&mut w, &s, 0, &mut |_, _| {}).unwrap();
    assert_eq!(r.spheres_held, n_out);
    let mut moved_inside = 0;
    for k in 0..w.spheres.len() {
        let id = w.spheres.id[k] as usize;
        let d = (w.spheres.position[k] - before[id]).length();
        if outside[id] {
            assert_eq!(d, 0.0, "held sphere {id} moved {d} m");
            assert_eq!(w.spheres.velocity[k], DVec3::ZERO);
            assert!(w.spheres.fixity(k).translation && w.spheres.fixity(k).rotation);
        } else if d > 1e-9 {
            moved_inside += 1;
        }
    }
    assert!(moved_inside > 0, "no free sphere moved under gravity");
    let e =
        error_of(&text.replace("fix_outside = { material = \"soil\"", "fix_outside = { material = \"clay\""));
    assert!(e.contains("stage[0].fix_outside.material") && e.contains("clay"), "{e}");
}
