//! Packings read from plain text and LAMMPS data files, and the errors for bad lines.

use tilth_geometry::{parse_points, DVec3, GeometryError};

fn err(text: &str) -> String {
    match parse_points(text, "pack.xyz") {
        Err(e @ GeometryError::Points { .. }) => e.to_string(),
        other => panic!("expected a Points error, got {other:?}"),
    }
}

#[test]
fn plain_text_with_and_without_radii() {
    let p = parse_points("# a comment\n0.1 0.2 0.3\n\n1e-3, 2e-3, 3e-3, 5e-3\n", "x").unwrap();
    assert_eq!(p.len(), 2);
    assert_eq!(p[0].centre, DVec3::new(0.1, 0.2, 0.3));
    assert_eq!(p[0].radius, None);
    assert_eq!(p[1].centre, DVec3::new(1e-3, 2e-3, 3e-3));
    assert_eq!(p[1].radius, Some(5e-3));
}

#[test]
fn lammps_sphere_style_sorted_by_id_radius_from_diameter() {
    let data = "title\n\n2 atoms\n1 atom types\n\n0 1 xlo xhi\n\nAtoms # sphere\n\n\
                2 1 0.01 2650 0.5 0.6 0.7\n1 1 0.02 2650 0.1 0.2 0.3 0 0 0\n\nVelocities\n\n1 0 0 0 0 0 0\n";
    let p = parse_points(data, "x.data").unwrap();
    assert_eq!(p.len(), 2);
    assert_eq!(p[0].centre, DVec3::new(0.1, 0.2, 0.3));
    assert_eq!(p[0].radius, Some(0.01));
    assert_eq!(p[1].centre, DVec3::new(0.5, 0.6, 0.7));
    assert_eq!(p[1].radius, Some(0.005));
}

#[test]
fn lammps_atomic_style_from_the_column_count() {
    let p = parse_points("t\n\n1 atoms\n\nAtoms\n\n7 1 1.5 2.5 3.5\n", "x.data").unwrap();
    assert_eq!(p, vec![tilth_geometry::PointSphere { centre: DVec3::new(1.5, 2.5, 3.5), radius: None }]);
}

#[test]
fn the_shipped_benchmark_state_reads_whole() {
    let text = include_str!("../../../bench/granular/settled.xyz");
    let p = parse_points(text, "settled.xyz").unwrap();
    assert_eq!(p.len(), 32_768);
    assert!(p.iter().all(|s| s.radius.is_none() && s.centre.z > 0.004 && s.centre.x < 0.32));
}

#[test]
fn malformed_lines_name_the_line_and_the_problem() {
    assert_eq!(
        err("0 0 0\n1 2\n"),
        "pack.xyz, line 2: expected 'x y z' or 'x y z r' (3 or 4 numbers), found 2 fields."
    );
    assert_eq!(err("0 0 zero\n"), "pack.xyz, line 1: 'zero' is not a number.");
    assert_eq!(err("0 0 nan\n"), "pack.xyz, line 1: 'nan' is not a finite number.");
    assert_eq!(err("0 0 0 -1\n"), "pack.xyz, line 1: radius -1 must be positive.");
    assert_eq!(err("# nothing\n"), "pack.xyz, line 0: no spheres in the file.");
    assert!(err("t\n\n3 atoms\n\nAtoms # sphere\n\n1 1 0.01 2650 0 0 0\n")
        .contains("declares 3 atoms but the Atoms section has 1"));
    assert!(err("t\n\nAtoms # sphere\n\n1 1 0.01 2650 0 0 0\n1 1 0.01 2650 1 0 0\n")
        .contains("atom id 1 appears twice"));
    assert!(err("t\n\nAtoms # full\n\n1 1 0 0 0 0 0\n").contains("atom style 'full' is not supported"));
    assert!(err("t\n\nAtoms\n\n1 1 0 0\n").contains("line 5: cannot tell the atom style from 4 columns"));
}
