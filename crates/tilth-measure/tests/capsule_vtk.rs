//! Capsules for ParaView: glyph points (`.vtu`) and tessellated surfaces (`.vtp`), read back
//! with vtkio; the surfaces checked for closure, orientation and radius.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use tilth_measure::{capsule_mesh, write_capsule_surfaces_vtp, write_capsules_vtu, DataArray, MeasureError};
use vtkio::model::{Attribute, CellType, DataSet, IOBuffer, Piece, VertexNumbers};
use vtkio::Vtk;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tilth-measure-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// vtkio reads appended raw data as XML text: a `<` or `&` byte in it would garble the read
/// (ParaView seeks by offset and has no such limit), so the test data must avoid both.
fn assert_vtkio_readable(path: &Path) {
    let bytes = std::fs::read(path).unwrap();
    let tag = b"<AppendedData encoding=\"raw\">";
    let start = bytes.windows(tag.len()).position(|w| w == tag).unwrap() + tag.len();
    let end = bytes.windows(15).rposition(|w| w == b"</AppendedData>").unwrap();
    let data = &bytes[start..end];
    assert!(!data.contains(&b'<') && !data.contains(&b'&'), "choose test values without '<' or '&' bytes");
}

fn f64s(buf: &IOBuffer) -> Vec<f64> {
    match buf {
        IOBuffer::F64(v) => v.clone(),
        other => panic!("expected Float64 data, got {other:?}"),
    }
}

fn arrays(attrs: &[Attribute]) -> HashMap<String, (u32, IOBuffer)> {
    attrs
        .iter()
        .map(|a| match a {
            Attribute::DataArray(d) => (d.name.clone(), (d.elem.num_comp(), d.data.clone())),
            Attribute::Field { name, .. } => panic!("unexpected field {name}"),
        })
        .collect()
}

const CENTRES: [[f64; 3]; 3] = [[0.5, 0.25, 0.125], [1.0, -0.5, 0.25], [0.75, 0.5, 0.0625]];
const AXES: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 0.6, 0.8], [0.0, 0.0, -1.0]];
const LENGTHS: [f64; 3] = [0.125, 0.25, 0.0625];
const RADII: [f64; 3] = [0.03125, 0.015625, 0.03125];

#[test]
fn capsule_points_read_back_with_vtkio() {
    let dir = scratch("capsules-vtu");
    let path = dir.join("residue_0000.vtu");
    let extra = [
        DataArray::vectors("velocity", vec![[1.0, 0.0, -1.0], [0.5, 0.25, 2.0], [-3.0, 8.0, 16.0]]),
        DataArray::vectors("angular_velocity", vec![[0.0, 0.0, 1.0], [2.0, 0.0, 0.0], [0.0, 4.0, 0.0]]),
        DataArray::ints("id", vec![7, 8, 9]),
        DataArray::ints("tracer", vec![0, 1, 0]),
    ];
    write_capsules_vtu(&path, &CENTRES, &AXES, &LENGTHS, &RADII, &extra).unwrap();
    assert_eq!(files(&dir), ["residue_0000.vtu"], "no temporary left behind");
    assert_vtkio_readable(&path);
    let header = String::from_utf8_lossy(&std::fs::read(&path).unwrap()[..600]).into_owned();
    assert!(header.contains("<PointData Scalars=\"radius\" Vectors=\"axis\">"), "{header}");

    let vtk = Vtk::import(&path).expect("vtkio reads the .vtu");
    let DataSet::UnstructuredGrid { pieces, .. } = vtk.data else { panic!("not an UnstructuredGrid") };
    let Piece::Inline(piece) = &pieces[0] else { panic!("piece not inline") };
    assert_eq!(piece.num_points(), 3);
    assert_eq!(f64s(&piece.points), CENTRES.iter().flatten().copied().collect::<Vec<_>>());
    assert_eq!(piece.cells.types, vec![CellType::Vertex; 3]);
    match &piece.cells.cell_verts {
        VertexNumbers::XML { connectivity, offsets } => {
            assert_eq!((connectivity, offsets), (&vec![0, 1, 2], &vec![1, 2, 3]));
        }
        other => panic!("unexpected cell layout {other:?}"),
    }
    let a = arrays(&piece.data.point);
    assert_eq!(a.len(), 7, "{:?}", a.keys());
    assert_eq!(a["axis"].0, 3);
    assert_eq!(f64s(&a["axis"].1), AXES.iter().flatten().copied().collect::<Vec<_>>());
    assert_eq!((a["length"].0, f64s(&a["length"].1)), (1, LENGTHS.to_vec()));
    assert_eq!((a["radius"].0, f64s(&a["radius"].1)), (1, RADII.to_vec()));
    assert_eq!(a["velocity"].0, 3);
    assert_eq!(f64s(&a["velocity"].1)[3..6], [0.5, 0.25, 2.0]);
    assert_eq!(a["angular_velocity"].0, 3);
    assert_eq!(a["id"].1, IOBuffer::I32(vec![7, 8, 9]));
    assert_eq!(a["tracer"].1, IOBuffer::I32(vec![0, 1, 0]));
}

#[test]
fn capsule_points_reject_bad_input_and_write_nothing() {
    let dir = scratch("capsules-vtu-bad");
    let p = dir.join("r.vtu");
    let w = |axes: &[[f64; 3]], lengths: &[f64], radii: &[f64], extra: &[DataArray]| {
        write_capsules_vtu(&p, &CENTRES, axes, lengths, radii, extra)
    };
    let not_unit = [[1.0, 0.0, 0.0], [0.0, 0.6, 0.7], [0.0, 0.0, -1.0]];
    assert!(matches!(w(&not_unit, &LENGTHS, &RADII, &[]), Err(MeasureError::Invalid(_))));
    assert!(
        matches!(w(&AXES, &[0.125, 0.25, 0.05], &RADII, &[]), Err(MeasureError::Invalid(_))),
        "length < 2r"
    );
    assert!(matches!(w(&AXES, &LENGTHS, &[0.03, -0.01, 0.03], &[]), Err(MeasureError::Invalid(_))));
    assert!(matches!(w(&AXES[..2], &LENGTHS, &RADII, &[]), Err(MeasureError::LengthMismatch { .. })));
    let short = [DataArray::scalars("speed", vec![1.0])];
    assert!(matches!(w(&AXES, &LENGTHS, &RADII, &short), Err(MeasureError::LengthMismatch { .. })));
    let taken = [DataArray::scalars("length", vec![1.0; 3])];
    assert!(matches!(w(&AXES, &LENGTHS, &RADII, &taken), Err(MeasureError::DuplicateName(_))));
    assert_eq!(files(&dir), Vec::<String>::new());
    // none at all is a valid, empty file
    write_capsules_vtu(&p, &[], &[], &[], &[], &[]).unwrap();
    assert!(Vtk::import(&p).is_ok());
}

/// Distance from `x` to segment a–b.
fn distance(a: [f64; 3], b: [f64; 3], x: [f64; 3]) -> f64 {
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let w = [x[0] - a[0], x[1] - a[1], x[2] - a[2]];
    let l2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
    let t = if l2 > 0.0 { ((w[0] * u[0] + w[1] * u[1] + w[2] * u[2]) / l2).clamp(0.0, 1.0) } else { 0.0 };
    ((w[0] - t * u[0]).powi(2) + (w[1] - t * u[1]).powi(2) + (w[2] - t * u[2]).powi(2)).sqrt()
}

/// A closed, consistently oriented surface: every directed edge once, and its reverse once
/// (so every undirected edge is shared by exactly two triangles that run it opposite ways).
fn assert_closed(triangles: &[[u32; 3]]) {
    let mut directed: HashMap<(u32, u32), usize> = HashMap::new();
    for t in triangles {
        assert!(t[0] != t[1] && t[1] != t[2] && t[0] != t[2], "degenerate triangle {t:?}");
        for k in 0..3 {
            *directed.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    for (&(a, b), &n) in &directed {
        assert_eq!(n, 1, "edge {a}→{b} used {n} times");
        assert_eq!(directed.get(&(b, a)), Some(&1), "edge {a}–{b} is on one triangle only");
    }
}

/// Volume enclosed by outward triangles (divergence theorem).
fn volume(v: &[[f64; 3]], t: &[[u32; 3]]) -> f64 {
    t.iter()
        .map(|tri| {
            let [a, b, c] = tri.map(|i| v[i as usize]);
            let cross = [b[1] * c[2] - b[2] * c[1], b[2] * c[0] - b[0] * c[2], b[0] * c[1] - b[1] * c[0]];
            (a[0] * cross[0] + a[1] * cross[1] + a[2] * cross[2]) / 6.0
        })
        .sum()
}

#[test]
fn capsule_mesh_is_closed_outward_and_at_radius() {
    let cases = [
        ([0.0, 0.0, 0.0], [0.1, 0.0, 0.0], 0.008_85, 12),
        ([0.1, 0.2, 0.3], [0.05, 0.27, 0.21], 0.01, 12),
        ([0.0, 0.0, 0.0], [0.0, 0.0, -0.2], 0.02, 7),
        ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 0.01, 16), // a sphere
        ([0.0, 0.0, 0.0], [0.0, 0.05, 0.0], 0.01, 3),
    ];
    for (p, q, r, segments) in cases {
        let (v, t) = capsule_mesh(p, q, r, segments);
        let rings = (segments / 4).max(1);
        let m = if p == q { 2 * rings - 1 } else { 2 * rings };
        assert_eq!((v.len(), t.len()), (2 + m * segments, 2 * m * segments));
        assert_closed(&t);
        for x in &v {
            assert!((distance(p, q, *x) - r).abs() < 1e-12, "vertex {x:?} of {p:?}–{q:?}");
        }
        let l = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) + (q[2] - p[2]).powi(2)).sqrt();
        let exact = std::f64::consts::PI * r * r * l + 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        let got = volume(&v, &t);
        // inscribed polygons: a little less than the true volume, and positive (outward)
        let lo = if segments >= 12 { 0.85 } else { 0.3 };
        assert!(got > lo * exact && got < exact, "{segments} segments: {got} of {exact}");
    }
}

/// One `DataArray` as the header declares it and the bytes its offset points at.
struct Declared {
    name: String,
    ty: String,
    components: usize,
    bytes: Vec<u8>,
}

/// Reads every array the way ParaView does: header attributes, then the appended raw block
/// at `offset` (a u64 byte count, then the bytes). A triangulated surface always has a `<`
/// byte (60) in its offsets past 20 triangles, which vtkio's text-based reader cannot take.
fn read_by_offsets(path: &Path) -> (String, Vec<Declared>) {
    let bytes = std::fs::read(path).unwrap();
    let tag = b"<AppendedData encoding=\"raw\">";
    let at = bytes.windows(tag.len()).position(|w| w == tag).unwrap();
    let header = String::from_utf8(bytes[..at].to_vec()).unwrap();
    let base = at + tag.len() + bytes[at + tag.len()..].iter().position(|&b| b == b'_').unwrap() + 1;
    let attr = |line: &str, key: &str| -> Option<String> {
        let k = format!(" {key}=\"");
        let s = line.find(&k)? + k.len();
        Some(line[s..s + line[s..].find('"')?].to_string())
    };
    let mut out = Vec::new();
    let mut last = base;
    for line in header.lines().filter(|l| l.trim_start().starts_with("<DataArray")) {
        let at = base + attr(line, "offset").unwrap().parse::<usize>().unwrap();
        assert_eq!(at, last, "blocks are contiguous, in header order");
        let n = u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap()) as usize;
        out.push(Declared {
            name: attr(line, "Name").unwrap_or_default(),
            ty: attr(line, "type").unwrap(),
            components: attr(line, "NumberOfComponents").map_or(1, |c| c.parse().unwrap()),
            bytes: bytes[at + 8..at + 8 + n].to_vec(),
        });
        last = at + 8 + n;
    }
    assert_eq!(&bytes[last..], b"\n  </AppendedData>\n</VTKFile>\n");
    (header, out)
}

fn le_f64(b: &[u8]) -> Vec<f64> {
    b.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect()
}

fn le_i64(b: &[u8]) -> Vec<i64> {
    b.chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().unwrap())).collect()
}

fn le_i32(b: &[u8]) -> Vec<i32> {
    b.chunks_exact(4).map(|c| i32::from_le_bytes(c.try_into().unwrap())).collect()
}

#[test]
fn capsule_surfaces_read_back_by_offsets() {
    let dir = scratch("capsules-vtp");
    let path = dir.join("residue_0000.vtp");
    let p = [[0.0, 0.0, 0.0], [0.5, 0.25, 0.125]];
    let q = [[0.125, 0.0, 0.0], [0.5, 0.5, 0.25]];
    let radii = [0.03125, 0.0625];
    let data = [
        DataArray::vectors("velocity", vec![[1.0, 2.0, 3.0], [-4.0, 5.0, -6.0]]),
        DataArray::ints("tracer", vec![1, 0]),
        DataArray::scalars("speed", vec![0.5, 0.25]),
    ];
    write_capsule_surfaces_vtp(&path, &p, &q, &radii, &data, 12).unwrap();
    assert_eq!(files(&dir), ["residue_0000.vtp"]);
    let (header, arrays) = read_by_offsets(&path);
    // 12 around, 3 rings a cap: 2 + 6·12 = 74 vertices and 144 triangles per capsule
    assert!(
        header.contains("NumberOfPoints=\"148\"") && header.contains("NumberOfPolys=\"288\""),
        "{header}"
    );
    let by = |n: &str| arrays.iter().find(|a| a.name == n).unwrap_or_else(|| panic!("no {n}"));
    let names: Vec<&str> = arrays.iter().map(|a| a.name.as_str()).collect();
    assert_eq!(names, ["capsule", "velocity", "tracer", "speed", "Points", "connectivity", "offsets"]);
    assert_eq!((by("Points").ty.as_str(), by("Points").components), ("Float64", 3));
    let pts: Vec<[f64; 3]> = le_f64(&by("Points").bytes).chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
    assert_eq!(pts.len(), 148);
    assert_eq!(le_i64(&by("offsets").bytes), (1..=288).map(|k| 3 * k).collect::<Vec<i64>>());
    let tris: Vec<[u32; 3]> = le_i64(&by("connectivity").bytes)
        .chunks(3)
        .map(|c| [c[0] as u32, c[1] as u32, c[2] as u32])
        .collect();
    assert_eq!(tris.len(), 288);
    assert_closed(&tris);
    let owner = le_i32(&by("capsule").bytes);
    assert_eq!(owner, [vec![0; 144], vec![1; 144]].concat());
    for (t, &k) in tris.iter().zip(&owner) {
        let k = k as usize;
        for &i in t {
            assert!((distance(p[k], q[k], pts[i as usize]) - radii[k]).abs() < 1e-12);
        }
    }
    // per-capsule data on every triangle of its capsule
    let vel = le_f64(&by("velocity").bytes);
    assert_eq!((by("velocity").components, vel.len()), (3, 288 * 3));
    assert_eq!(vel[..3], [1.0, 2.0, 3.0]);
    assert_eq!(vel[143 * 3..144 * 3], [1.0, 2.0, 3.0]);
    assert_eq!(vel[144 * 3..145 * 3], [-4.0, 5.0, -6.0]);
    assert_eq!(
        (by("tracer").ty.as_str(), le_i32(&by("tracer").bytes)),
        ("Int32", [vec![1; 144], vec![0; 144]].concat())
    );
    assert_eq!(le_f64(&by("speed").bytes), [vec![0.5; 144], vec![0.25; 144]].concat());
}

/// vtkio reads a surface small enough that no offset or index is a `<` or `&` byte: a
/// capsule of 3 segments around (8 vertices, 12 triangles) along x.
#[test]
fn a_small_capsule_surface_reads_back_with_vtkio() {
    let dir = scratch("capsules-vtp-vtkio");
    let path = dir.join("c.vtp");
    // a search over a few placements for one whose coordinates avoid the two bytes
    let placed = (0..64).find_map(|k| {
        let x = 0.5 + 0.125 * k as f64;
        write_capsule_surfaces_vtp(&path, &[[x, 0.0, 0.0]], &[[x + 0.25, 0.0, 0.0]], &[0.0625], &[], 3)
            .unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let tag = b"<AppendedData encoding=\"raw\">";
        let s = bytes.windows(tag.len()).position(|w| w == tag).unwrap() + tag.len();
        let data = &bytes[s..bytes.len() - 28];
        (!data.contains(&b'<') && !data.contains(&b'&')).then_some(x)
    });
    let x = placed.expect("some placement has clean bytes");
    assert_vtkio_readable(&path);
    let vtk = Vtk::import(&path).expect("vtkio reads the .vtp");
    let DataSet::PolyData { pieces, .. } = vtk.data else { panic!("not PolyData") };
    let Piece::Inline(piece) = &pieces[0] else { panic!("piece not inline") };
    assert_eq!((piece.num_points(), piece.num_polys()), (8, 12));
    let pts: Vec<[f64; 3]> = f64s(&piece.points).chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
    for v in &pts {
        assert!((distance([x, 0.0, 0.0], [x + 0.25, 0.0, 0.0], *v) - 0.0625).abs() < 1e-12);
    }
    let VertexNumbers::XML { connectivity, .. } = piece.polys.clone().unwrap() else { panic!() };
    let tris: Vec<[u32; 3]> =
        connectivity.chunks(3).map(|c| [c[0] as u32, c[1] as u32, c[2] as u32]).collect();
    assert_closed(&tris);
    assert_eq!(arrays(&piece.data.cell)["capsule"].1, IOBuffer::I32(vec![0; 12]));
}

#[test]
fn capsule_surfaces_reject_bad_input_and_write_nothing() {
    let dir = scratch("capsules-vtp-bad");
    let path = dir.join("r.vtp");
    let p = [[0.0; 3]];
    let q = [[0.1, 0.0, 0.0]];
    assert!(matches!(
        write_capsule_surfaces_vtp(&path, &p, &q, &[0.01], &[], 2),
        Err(MeasureError::Invalid(_))
    ));
    assert!(matches!(
        write_capsule_surfaces_vtp(&path, &p, &q, &[0.0], &[], 12),
        Err(MeasureError::Invalid(_))
    ));
    let nan = [[f64::NAN, 0.0, 0.0]];
    assert!(matches!(
        write_capsule_surfaces_vtp(&path, &p, &nan, &[0.01], &[], 12),
        Err(MeasureError::Invalid(_))
    ));
    assert!(matches!(
        write_capsule_surfaces_vtp(&path, &p, &[], &[0.01], &[], 12),
        Err(MeasureError::LengthMismatch { .. })
    ));
    let two = [DataArray::ints("id", vec![1, 2])];
    assert!(matches!(
        write_capsule_surfaces_vtp(&path, &p, &q, &[0.01], &two, 12),
        Err(MeasureError::LengthMismatch { .. })
    ));
    let taken = [DataArray::ints("capsule", vec![1])];
    assert!(matches!(
        write_capsule_surfaces_vtp(&path, &p, &q, &[0.01], &taken, 12),
        Err(MeasureError::DuplicateName(_))
    ));
    assert_eq!(files(&dir), Vec::<String>::new());
}
