//! Fuzzing the mesh and packing readers: valid STL (binary and ASCII), OBJ and point files,
//! randomly damaged (bytes flipped, cut short, counts made wrong, garbage inserted), and raw
//! random bytes must each load or be refused with an error value that names the source —
//! never a panic, never a mesh with non-finite vertices or out-of-range indices.
//!
//! Cases per property: 300 by default (seconds, for CI); `TILTH_FUZZ_CASES=100000` for a
//! long run by hand (see docs/testing.md).

use proptest::prelude::*;
use tilth_geometry::{open_box, parse_points, write_stl_ascii, write_stl_binary, DVec3, TriMesh};

fn config(default: u32) -> ProptestConfig {
    let cases = std::env::var("TILTH_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(default);
    ProptestConfig { cases, failure_persistence: None, ..ProptestConfig::default() }
}

fn scratch(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("tilth-geometry-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// The bytes of a small valid mesh written as binary STL, ASCII STL and OBJ (once per
/// process: the properties run in parallel).
fn samples() -> &'static [Vec<u8>; 3] {
    static SAMPLES: std::sync::OnceLock<[Vec<u8>; 3]> = std::sync::OnceLock::new();
    SAMPLES.get_or_init(write_samples)
}

fn write_samples() -> [Vec<u8>; 3] {
    let mesh = open_box(DVec3::ZERO, DVec3::new(0.1, 0.2, 0.3)).unwrap();
    let (b, a) = (scratch("box.stl"), scratch("box_ascii.stl"));
    write_stl_binary(&b, &mesh).unwrap();
    write_stl_ascii(&a, &mesh).unwrap();
    let mut obj = String::new();
    for v in &mesh.vertices {
        obj += &format!("v {} {} {}\n", v.x, v.y, v.z);
    }
    for t in &mesh.triangles {
        obj += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    [std::fs::read(b).unwrap(), std::fs::read(a).unwrap(), obj.into_bytes()]
}

#[derive(Clone, Debug)]
enum Damage {
    Flip(usize, u8),
    Cut(usize),
    Insert(usize, Vec<u8>),
    /// Overwrite the binary STL's triangle count (bytes 80..84).
    Count(u32),
}

fn damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Damage::Flip(i, b)),
        any::<usize>().prop_map(Damage::Cut),
        (any::<usize>(), proptest::collection::vec(any::<u8>(), 1..12))
            .prop_map(|(i, b)| Damage::Insert(i, b)),
        prop_oneof![Just(0u32), Just(u32::MAX), Just(13), any::<u32>()].prop_map(Damage::Count),
    ]
}

fn apply(mut bytes: Vec<u8>, damages: &[Damage]) -> Vec<u8> {
    for d in damages {
        let n = bytes.len().max(1);
        match d {
            Damage::Flip(i, b) if !bytes.is_empty() => bytes[i % n] ^= b | 1,
            Damage::Flip(..) => {}
            Damage::Cut(i) => bytes.truncate(i % n),
            Damage::Insert(i, b) => {
                let at = i % (bytes.len() + 1);
                bytes.splice(at..at, b.iter().copied());
            }
            Damage::Count(c) if bytes.len() >= 84 => bytes[80..84].copy_from_slice(&c.to_le_bytes()),
            Damage::Count(_) => {}
        }
    }
    bytes
}

/// Loads `bytes` the way a scenario's mesh is loaded (through a file named `name`).
fn load_bytes(bytes: &[u8], name: &str) -> Result<TriMesh, String> {
    let path = scratch(name);
    std::fs::write(&path, bytes).unwrap();
    tilth_geometry::load(&path).map(|(m, _)| m).map_err(|e| e.to_string())
}

fn sound(mesh: &TriMesh) -> bool {
    let n = mesh.vertices.len() as u32;
    mesh.vertices.iter().all(|v| v.is_finite()) && mesh.triangles.iter().all(|t| t.iter().all(|&i| i < n))
}

proptest! {
    #![proptest_config(config(300))]

    #[test]
    fn a_damaged_stl_loads_soundly_or_is_refused_naming_the_source(
        ascii in any::<bool>(),
        damages in proptest::collection::vec(damage(), 1..4),
    ) {
        let base = samples()[usize::from(ascii)].clone();
        let bytes = apply(base, &damages);
        match load_bytes(&bytes, "fuzz.stl") {
            Ok(mesh) => prop_assert!(sound(&mesh)),
            Err(e) => prop_assert!(e.contains("fuzz.stl"), "{e}"),
        }
    }

    #[test]
    fn random_bytes_are_no_stl(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        if let Ok(mesh) = load_bytes(&bytes, "noise.stl") {
            prop_assert!(sound(&mesh));
        }
    }

    #[test]
    fn a_damaged_obj_loads_soundly_or_is_refused_naming_the_file(
        damages in proptest::collection::vec(damage(), 1..4),
        k in any::<u32>(),
    ) {
        let bytes = apply(samples()[2].clone(), &damages);
        let path = scratch(&format!("case_{k}.obj"));
        std::fs::write(&path, &bytes).unwrap();
        let r = tilth_geometry::load(&path);
        let _ = std::fs::remove_file(&path);
        match r {
            Ok((mesh, _)) => prop_assert!(sound(&mesh)),
            Err(e) => prop_assert!(e.to_string().contains(&format!("case_{k}.obj")), "{e}"),
        }
    }

    #[test]
    fn a_damaged_point_file_is_read_or_refused_naming_the_file(
        damages in proptest::collection::vec(damage(), 1..4),
        lammps in any::<bool>(),
    ) {
        let text = if lammps {
            "# packing\n\n2 atoms\n1 atom types\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n\nAtoms # sphere\n\n1 1 0.01 2650 0.1 0.1 0.1\n2 1 0.01 2650 0.3 0.1 0.1\n"
        } else {
            "0.1 0.1 0.1 0.005\n0.2 0.1 0.1 0.005\n0.3 0.1 0.1\n"
        };
        let bytes = apply(text.as_bytes().to_vec(), &damages);
        let text = String::from_utf8_lossy(&bytes);
        match parse_points(&text, "fuzz.xyz") {
            Ok(points) => prop_assert!(points.iter().all(|p| p.centre.is_finite() && p.radius.map_or(true, |r| r.is_finite() && r > 0.0))),
            Err(e) => prop_assert!(e.to_string().contains("fuzz.xyz"), "{e}"),
        }
    }
}
