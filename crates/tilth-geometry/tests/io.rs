//! STL and OBJ reading and writing, and bad files.

use std::path::PathBuf;

use tilth_geometry::*;

/// A fresh folder for one test's files, removed when the test ends.
struct Scratch(PathBuf);

impl Scratch {
    fn join(&self, name: impl AsRef<std::path::Path>) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn scratch(test: &str) -> Scratch {
    let d = std::env::temp_dir().join(format!("tilth-geometry-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    Scratch(d)
}

fn small_disc() -> TriMesh {
    ConcaveDisc { segments_around: 64, rings: 8, ..ConcaveDisc::thesis_508() }.mesh().unwrap()
}

fn assert_same_triangles(a: &TriMesh, b: &TriMesh, rel: f64) {
    assert_eq!(a.triangles.len(), b.triangles.len());
    let scale = a.diagonal();
    let mut worst: f64 = 0.0;
    for i in 0..a.triangles.len() {
        for (p, q) in a.triangle(i).iter().zip(b.triangle(i)) {
            worst = worst.max((*p - q).length() / scale);
        }
    }
    assert!(worst < rel, "largest corner difference {worst:e} of the diagonal");
}

#[test]
fn stl_round_trip_binary_and_ascii() {
    let dir = scratch("roundtrip");
    let m = NotchedDisc {
        base: ConcaveDisc { segments_around: 96, rings: 8, ..ConcaveDisc::thesis_508() },
        ..NotchedDisc::thesis_508()
    }
    .mesh()
    .unwrap();
    for (name, ascii) in [("disc_bin.stl", false), ("disc_ascii.STL", true)] {
        let path = dir.join(name);
        if ascii {
            write_stl_ascii(&path, &m).unwrap();
        } else {
            write_stl_binary(&path, &m).unwrap();
        }
        let (back, report) = load(&path).unwrap();
        assert_eq!(report.format, if ascii { MeshFormat::StlAscii } else { MeshFormat::StlBinary });
        assert_eq!(report.input_vertices, 3 * m.triangles.len());
        assert_eq!(report.vertices, m.vertices.len(), "welded back to the shared vertices");
        assert_eq!(report.welded_vertices, 3 * m.triangles.len() - m.vertices.len());
        assert!(report.is_clean_solid() && report.warnings.is_empty(), "{:?}", report.warnings);
        assert!(report.source.ends_with(name));
        // Same triangles, corner for corner, to f32 precision.
        assert_same_triangles(&m, &back, 1e-6);
        assert!(((report.volume - m.volume()) / m.volume()).abs() < 1e-5);
    }
}

#[test]
fn unit_scale_on_load() {
    let dir = scratch("scale");
    let m = small_disc();
    let mut mm = m.clone();
    mm.scale(1000.0); // as a CAD program would export it, in mm
    let path = dir.join("disc_mm.stl");
    write_stl_binary(&path, &mm).unwrap();
    let (back, report) = load_scaled(&path, 1e-3).unwrap();
    assert_eq!(report.scale, 1e-3);
    assert_same_triangles(&m, &back, 1e-6);
    assert!((measure::rim_radius(&back) - 0.254).abs() < 1e-6);
    assert!(matches!(load_scaled(&path, 0.0), Err(GeometryError::InvalidParameter { .. })));
}

#[test]
fn binary_stl_with_solid_header_is_read_as_binary() {
    let dir = scratch("solidheader");
    let m = small_disc();
    let path = dir.join("sw.stl");
    write_stl_binary(&path, &m).unwrap();
    let mut bytes = std::fs::read(&path).unwrap();
    bytes[..20].copy_from_slice(b"solid SolidWorks exp");
    std::fs::write(&path, &bytes).unwrap();
    let (back, report) = load(&path).unwrap();
    assert_eq!(report.format, MeshFormat::StlBinary);
    assert_eq!(back.triangles.len(), m.triangles.len());
    assert!(report.warnings.is_empty());
    // Trailing bytes after the declared triangles: read, with a warning.
    bytes.extend_from_slice(&[7u8; 30]);
    std::fs::write(&path, &bytes).unwrap();
    let (back, report) = load(&path).unwrap();
    assert_eq!(back.triangles.len(), m.triangles.len());
    assert!(report.warnings[0].contains("30 bytes after"), "{:?}", report.warnings);
}

#[test]
fn truncated_binary_stl_is_an_error() {
    let dir = scratch("truncated");
    let m = small_disc();
    let path = dir.join("cut.stl");
    write_stl_binary(&path, &m).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let n = m.triangles.len() as u64;
    for cut in [10usize, 50 * 7 + 3] {
        std::fs::write(&path, &bytes[..bytes.len() - cut]).unwrap();
        let e = load(&path).unwrap_err();
        match &e {
            GeometryError::TruncatedStl { declared, expected, actual, .. } => {
                assert_eq!(*declared, n);
                assert_eq!(*expected, 84 + 50 * n);
                assert_eq!(*actual, 84 + 50 * n - cut as u64);
            }
            other => panic!("expected TruncatedStl, got {other}"),
        }
        let msg = e.to_string();
        assert!(msg.contains("cut.stl") && msg.contains("truncated"), "{msg}");
    }
    // Shorter than a header, not text either.
    std::fs::write(&path, [1u8, 2, 3, 4, 5]).unwrap();
    assert!(matches!(load(&path), Err(GeometryError::NotStl { actual: 5, .. })));
}

#[test]
fn empty_missing_and_unsupported_files() {
    let dir = scratch("empty");
    for name in ["empty.stl", "empty.obj"] {
        let path = dir.join(name);
        std::fs::write(&path, b"").unwrap();
        let e = load(&path).unwrap_err();
        assert!(matches!(e, GeometryError::EmptyFile { .. }), "{e}");
        assert!(e.to_string().contains(name) && e.to_string().contains("empty"));
    }
    let path = dir.join("nofacets.stl");
    std::fs::write(&path, b"solid nothing\nendsolid nothing\n").unwrap();
    assert!(matches!(load(&path), Err(GeometryError::NoTriangles { .. })));
    let path = dir.join("faceless.obj");
    std::fs::write(&path, b"v 0 0 0\nv 1 0 0\nv 0 1 0\n").unwrap();
    assert!(matches!(load(&path), Err(GeometryError::NoTriangles { .. })));
    let e = load(dir.join("missing.stl")).unwrap_err();
    assert!(matches!(e, GeometryError::Read { .. }) && e.to_string().contains("missing.stl"), "{e}");
    let path = dir.join("tool.step");
    std::fs::write(&path, b"ISO-10303-21;").unwrap();
    let e = load(&path).unwrap_err();
    assert!(matches!(e, GeometryError::UnsupportedFormat { .. }) && e.to_string().contains(".stl"), "{e}");
}

#[test]
fn nan_vertex_in_files_is_named() {
    let dir = scratch("nan");
    let m = small_disc();
    let path = dir.join("nan.stl");
    write_stl_binary(&path, &m).unwrap();
    let mut bytes = std::fs::read(&path).unwrap();
    // Facet 2, corner 1, y: header 84 + 50·2, then normal (12) and corner 0 (12), then x (4).
    let off = 84 + 50 * 2 + 12 + 12 + 4;
    bytes[off..off + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    std::fs::write(&path, &bytes).unwrap();
    let e = load(&path).unwrap_err();
    assert!(matches!(e, GeometryError::NonFiniteVertex { vertex: 7, .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("vertex 7") && msg.contains("facet 2, corner 1") && msg.contains("nan.stl"),
        "{msg}"
    );

    // ASCII STL: stl_io refuses the number; the facet is named.
    let path = dir.join("nan_ascii.stl");
    std::fs::write(
        &path,
        "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n\
         facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 NaN 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n",
    )
    .unwrap();
    let e = load(&path).unwrap_err();
    assert!(matches!(e, GeometryError::StlParse { facet: 1, .. }), "{e}");

    // OBJ: named by its OBJ number and line.
    let path = dir.join("nan.obj");
    std::fs::write(&path, "# t\nv 0 0 0\nv 1 0 0\nv 0 nan 0\nf 1 2 3\n").unwrap();
    let e = load(&path).unwrap_err();
    assert!(matches!(e, GeometryError::NonFiniteVertex { vertex: 2, .. }), "{e}");
    assert!(e.to_string().contains("OBJ vertex 3 on line 4"), "{e}");
}

#[test]
fn stl_with_a_zero_area_facet_loads_with_a_warning() {
    let dir = scratch("zeroarea");
    let cube = plate(DVec3::splat(0.5), DVec3::X, DVec3::Y, 1.0, 1.0, 1.0).unwrap();
    let mut m = cube.clone();
    m.triangles.push([0, 1, 1]); // collapsed facet
    let path = dir.join("cube_bad.stl");
    write_stl_ascii(&path, &m).unwrap();
    let (back, report) = load(&path).unwrap();
    assert_eq!(report.degenerate_triangles, vec![12]);
    assert_eq!(back.triangles.len(), 12);
    assert!(report.is_clean_solid());
    assert_eq!(report.warnings.len(), 1);
    assert!(report.warnings[0].contains("dropped 1 degenerate"));
}

#[test]
fn obj_cube_written_by_the_test() {
    let dir = scratch("obj");
    let path = dir.join("cube.obj");
    // Unit cube with quad faces (outward, counter-clockwise), a vt/vn-style face and a comment.
    std::fs::write(
        &path,
        "# unit cube\no cube\n\
         v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
         vn 0 0 -1\n\
         f 1//1 4//1 3//1 2//1\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n",
    )
    .unwrap();
    let (m, report) = load(&path).unwrap();
    assert_eq!(report.format, MeshFormat::Obj);
    assert_eq!((m.vertices.len(), m.triangles.len()), (8, 12));
    assert!(report.is_clean_solid(), "{report:?}");
    assert!((report.volume - 1.0).abs() < 1e-12);
    assert!((report.surface_area - 6.0).abs() < 1e-12);
    // In millimetres.
    let (mm, _) = load_scaled(&path, 1e-3).unwrap();
    assert!((mm.volume() - 1e-9).abs() < 1e-21);

    // A broken face index is an error, not a panic.
    let bad = dir.join("bad.obj");
    std::fs::write(&bad, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n").unwrap();
    let e = load(&bad).unwrap_err();
    assert!(matches!(e, GeometryError::ObjParse { .. }), "{e}");
}

#[test]
fn ascii_stl_variants() {
    let dir = scratch("ascii");
    let facet = "facet normal 0 0 1\n outer loop\n  vertex 0 0 0\n  vertex 1 0 0\n  vertex 0 1 0\n endloop\nendfacet\n";
    // Bare "solid" line, CRLF line ends, leading blank line.
    let text = format!("\nsolid\r\n{}endsolid\r\n", facet.replace('\n', "\r\n"));
    let path = dir.join("one.stl");
    std::fs::write(&path, text).unwrap();
    let (m, r) = load(&path).unwrap();
    assert_eq!(m.triangles.len(), 1);
    assert_eq!(r.boundary_edges, 3);
    assert!((m.area(0) - 0.5).abs() < 1e-12);
    // Several solids in one file (CAD assemblies): all are read.
    let two = format!(
        "solid a\n{facet}endsolid a\nsolid b\n{}endsolid b\n",
        facet
            .replace("vertex 0 0 0", "vertex 0 0 1")
            .replace("vertex 1 0 0", "vertex 1 0 1")
            .replace("vertex 0 1 0", "vertex 0 1 1")
    );
    std::fs::write(&path, two).unwrap();
    let (m, r) = load(&path).unwrap();
    assert_eq!((m.triangles.len(), r.pieces), (2, 2));
    assert!((m.aabb().1.z - 1.0).abs() < 1e-12);
    // A damaged facet is an error naming it (counted across solids).
    std::fs::write(
        &path,
        format!(
            "solid a\n{facet}endsolid a\nsolid b\n{facet}{facet}facet normal 0 0 1\nouter loop\nvertex 0 0\n"
        ),
    )
    .unwrap();
    assert!(matches!(load(&path), Err(GeometryError::StlParse { facet: 3, .. })));
    // A damaged facet is an error naming it.
    std::fs::write(&path, format!("solid x\n{facet}facet normal 0 0 1\nouter loop\nvertex 0 0\n")).unwrap();
    assert!(matches!(load(&path), Err(GeometryError::StlParse { facet: 1, .. })));
}

#[test]
fn garbage_files_give_errors_not_panics() {
    let dir = scratch("garbage");
    let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        s
    };
    let mut errors = 0;
    for i in 0..300 {
        let len = (next() % 700) as usize;
        let mut bytes: Vec<u8> = (0..len).map(|_| next() as u8).collect();
        match i % 4 {
            // Text that starts like an ASCII STL.
            1 => {
                let mut t = b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 1 2 3\n".to_vec();
                t.extend(bytes.iter().map(|b| b" 0123456789.e-+\nvertexfacet"[(*b % 27) as usize]));
                bytes = t;
            }
            // A binary STL whose size matches its count: random floats (NaN, inf, huge, tiny).
            2 => {
                let n = (next() % 6) as u32;
                bytes.resize(84 + 50 * n as usize, 0);
                bytes[80..84].copy_from_slice(&n.to_le_bytes());
                for b in bytes.iter_mut().skip(84) {
                    *b = next() as u8;
                }
            }
            // A count far beyond the file.
            3 if len >= 84 => bytes[80..84].copy_from_slice(&u32::MAX.to_le_bytes()),
            _ => {}
        }
        for ext in ["stl", "obj"] {
            let path = dir.join(format!("g{i}.{ext}"));
            std::fs::write(&path, &bytes).unwrap();
            if load(&path).is_err() {
                errors += 1;
            }
        }
    }
    assert!(errors > 300, "most garbage is rejected ({errors} of 600)");
}
