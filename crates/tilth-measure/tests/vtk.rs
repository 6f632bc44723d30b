//! The VTK writers, read back two ways: with vtkio (an independent reader), and by the
//! offsets the header declares (the way ParaView's reader seeks into appended raw data).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use tilth_measure::{write_mesh_vtp, write_particles_vtu, DataArray, MeasureError, Pvd};
use vtkio::model::{Attribute, CellType, DataSet, IOBuffer, Piece, VertexNumbers};
use vtkio::Vtk;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tilth-measure-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Files in `dir` other than `keep` (left-over temporaries would show here).
fn others(dir: &Path, keep: &[&str]) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !keep.contains(&n.as_str()))
        .collect();
    v.sort();
    v
}

/// vtkio reads appended raw data as XML text, so a `<` or `&` byte in the binary part would
/// end or garble it (ParaView seeks by offset and has no such limit). The vtkio tests use
/// values whose bytes avoid both; this says so if a change of test data breaks that.
fn assert_vtkio_readable(path: &Path) {
    let bytes = std::fs::read(path).unwrap();
    let start = find(&bytes, b"<AppendedData encoding=\"raw\">").unwrap();
    let end = rfind(&bytes, b"</AppendedData>").unwrap();
    let data = &bytes[start + 29..end];
    assert!(
        !data.contains(&b'<') && !data.contains(&b'&'),
        "test data has a '<' or '&' byte in the raw block: vtkio cannot read it (choose other values)"
    );
}

fn find(h: &[u8], n: &[u8]) -> Option<usize> {
    h.windows(n.len()).position(|w| w == n)
}

fn rfind(h: &[u8], n: &[u8]) -> Option<usize> {
    h.windows(n.len()).rposition(|w| w == n)
}

fn f64s(buf: &IOBuffer) -> Vec<f64> {
    match buf {
        IOBuffer::F64(v) => v.clone(),
        other => panic!("expected Float64 data, got {other:?}"),
    }
}

fn point_arrays(attrs: &[Attribute]) -> HashMap<String, (u32, IOBuffer)> {
    attrs
        .iter()
        .map(|a| match a {
            Attribute::DataArray(d) => (d.name.clone(), (d.elem.num_comp(), d.data.clone())),
            Attribute::Field { name, .. } => panic!("unexpected field {name}"),
        })
        .collect()
}

const POINTS: [[f64; 3]; 3] = [[0.0, 0.0, 0.0], [1.5, -2.25, 0.5], [0.125, 3.0, -4.5]];
const RADIUS: [f64; 3] = [0.5, 0.25, 1.0];

fn particle_arrays() -> Vec<DataArray> {
    vec![
        DataArray::scalars("overlap", vec![1.0, 2.0, 4.0]),
        DataArray::vectors("velocity", vec![[1.0, 0.0, -1.0], [0.5, 0.25, 2.0], [-3.0, 8.0, 16.0]]),
        DataArray::ints("material", vec![1, 2, 7]),
    ]
}

#[test]
fn particles_read_back_with_vtkio() {
    let dir = scratch("vtu");
    let path = dir.join("particles_0000.vtu");
    write_particles_vtu(&path, &POINTS, &RADIUS, &particle_arrays()).unwrap();
    assert_eq!(others(&dir, &["particles_0000.vtu"]), Vec::<String>::new());
    assert_vtkio_readable(&path);

    let vtk = Vtk::import(&path).expect("vtkio reads the .vtu");
    let DataSet::UnstructuredGrid { pieces, .. } = vtk.data else { panic!("not an UnstructuredGrid") };
    assert_eq!(pieces.len(), 1);
    let Piece::Inline(piece) = &pieces[0] else { panic!("piece not inline") };

    let flat: Vec<f64> = POINTS.iter().flatten().copied().collect();
    assert_eq!(f64s(&piece.points), flat);

    // One VTK_VERTEX cell per particle.
    assert_eq!(piece.cells.types, vec![CellType::Vertex; 3]);
    match &piece.cells.cell_verts {
        VertexNumbers::XML { connectivity, offsets } => {
            assert_eq!(connectivity, &vec![0, 1, 2]);
            assert_eq!(offsets, &vec![1, 2, 3]);
        }
        other => panic!("unexpected cell layout {other:?}"),
    }

    let arrays = point_arrays(&piece.data.point);
    assert_eq!(arrays.len(), 4, "radius + 3 arrays: {:?}", arrays.keys());
    let (nc, radius) = &arrays["radius"];
    assert_eq!((*nc, f64s(radius)), (1, RADIUS.to_vec()));
    let (nc, overlap) = &arrays["overlap"];
    assert_eq!((*nc, f64s(overlap)), (1, vec![1.0, 2.0, 4.0]));
    let (nc, vel) = &arrays["velocity"];
    assert_eq!(*nc, 3);
    assert_eq!(f64s(vel), vec![1.0, 0.0, -1.0, 0.5, 0.25, 2.0, -3.0, 8.0, 16.0]);
    let (nc, mat) = &arrays["material"];
    assert_eq!(*nc, 1);
    assert_eq!(mat, &IOBuffer::I32(vec![1, 2, 7]));
    // No cell arrays.
    assert!(piece.data.cell.is_empty());
}

/// What the header declares, array by array.
#[derive(Debug)]
struct Declared {
    name: String,
    ty: String,
    components: usize,
    bytes: Vec<u8>,
}

/// Reads every `DataArray` the way ParaView does: header attributes, then the appended raw
/// block at `offset` (a u64 byte count, then the bytes).
fn read_by_offsets(path: &Path) -> (String, Vec<Declared>) {
    let bytes = std::fs::read(path).unwrap();
    let tag = b"<AppendedData encoding=\"raw\">";
    let at = find(&bytes, tag).expect("appended data element");
    let header = String::from_utf8(bytes[..at].to_vec()).expect("header is text");
    let underscore = at + tag.len() + bytes[at + tag.len()..].iter().position(|&b| b == b'_').unwrap();
    let base = underscore + 1;
    assert!(header.contains("byte_order=\"LittleEndian\""));
    assert!(header.contains("header_type=\"UInt64\""));
    let attr = |line: &str, key: &str| -> Option<String> {
        let k = format!(" {key}=\"");
        let s = line.find(&k)? + k.len();
        Some(unescape(&line[s..s + line[s..].find('"')?]))
    };
    let mut out = Vec::new();
    let mut last_end = base;
    for line in header.lines().filter(|l| l.trim_start().starts_with("<DataArray")) {
        assert_eq!(attr(line, "format").as_deref(), Some("appended"), "{line}");
        let offset: usize = attr(line, "offset").unwrap().parse().unwrap();
        let at = base + offset;
        assert_eq!(at, last_end, "blocks are contiguous, in header order");
        let n = u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap()) as usize;
        out.push(Declared {
            name: attr(line, "Name").unwrap_or_default(),
            ty: attr(line, "type").unwrap(),
            components: attr(line, "NumberOfComponents").map_or(1, |c| c.parse().unwrap()),
            bytes: bytes[at + 8..at + 8 + n].to_vec(),
        });
        last_end = at + 8 + n;
    }
    assert_eq!(&bytes[last_end..], b"\n  </AppendedData>\n</VTKFile>\n");
    (header, out)
}

fn unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

fn as_f64(b: &[u8]) -> Vec<f64> {
    b.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect()
}

fn as_i64(b: &[u8]) -> Vec<i64> {
    b.chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().unwrap())).collect()
}

fn as_i32(b: &[u8]) -> Vec<i32> {
    b.chunks_exact(4).map(|c| i32::from_le_bytes(c.try_into().unwrap())).collect()
}

#[test]
fn particles_layout_by_offsets_with_any_bytes() {
    // Values whose bytes include '<' (0x3C) and '&' (0x26): fine for an offset reader.
    let dir = scratch("vtu-bytes");
    let path = dir.join("p.vtu");
    let odd = f64::from_bits(0x3C26_3C26_3C26_3C26);
    let points = [[odd, 1.0, 2.0], [3.0, odd, 5.0]];
    let radius = [odd, 0.01];
    let data = [DataArray::ints("id & <tag>", vec![60, 38]), DataArray::scalars("s", vec![f64::NAN, -0.0])];
    write_particles_vtu(&path, &points, &radius, &data).unwrap();
    let (header, arrays) = read_by_offsets(&path);
    assert!(header.contains("Name=\"id &amp; &lt;tag&gt;\""), "{header}");
    assert!(header.contains("<Piece NumberOfPoints=\"2\" NumberOfCells=\"2\">"));
    let names: Vec<&str> = arrays.iter().map(|a| a.name.as_str()).collect();
    assert_eq!(names, ["radius", "id & <tag>", "s", "Points", "connectivity", "offsets", "types"]);
    let by = |n: &str| arrays.iter().find(|a| a.name == n).unwrap();
    assert_eq!(as_f64(&by("radius").bytes), radius.to_vec());
    assert_eq!((by("id & <tag>").ty.as_str(), as_i32(&by("id & <tag>").bytes)), ("Int32", vec![60, 38]));
    let s = as_f64(&by("s").bytes);
    assert!(s[0].is_nan() && s[1] == 0.0 && s[1].is_sign_negative());
    let p = by("Points");
    assert_eq!((p.ty.as_str(), p.components), ("Float64", 3));
    assert_eq!(as_f64(&p.bytes)[..3], [odd, 1.0, 2.0]);
    assert_eq!(as_i64(&by("connectivity").bytes), vec![0, 1]);
    assert_eq!(as_i64(&by("offsets").bytes), vec![1, 2]);
    assert_eq!((by("types").ty.as_str(), by("types").bytes.clone()), ("UInt8", vec![1, 1]));
}

#[test]
fn empty_particle_set_is_a_valid_file() {
    let dir = scratch("vtu-empty");
    let path = dir.join("e.vtu");
    write_particles_vtu(&path, &[], &[], &[DataArray::scalars("v", vec![])]).unwrap();
    let vtk = Vtk::import(&path).expect("vtkio reads an empty grid");
    let DataSet::UnstructuredGrid { pieces, .. } = vtk.data else { panic!() };
    let Piece::Inline(piece) = &pieces[0] else { panic!() };
    assert_eq!(piece.num_points(), 0);
    let (_, arrays) = read_by_offsets(&path);
    assert!(arrays.iter().all(|a| a.bytes.is_empty()));
}

#[test]
fn mesh_reads_back_with_vtkio() {
    let dir = scratch("vtp");
    let path = dir.join("tool_0000.vtp");
    let vertices = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.5, 0.0], [0.0, 0.5, 0.25]];
    let triangles = [[0, 1, 2], [0, 2, 3]];
    let cells = [
        DataArray::scalars("pressure", vec![1250.0, 2.5]),
        DataArray::vectors("force", vec![[1.0, 2.0, 3.0], [-4.0, 5.0, -6.0]]),
        DataArray::ints("face", vec![3, 4]),
    ];
    write_mesh_vtp(&path, &vertices, &triangles, &cells).unwrap();
    assert_eq!(others(&dir, &["tool_0000.vtp"]), Vec::<String>::new());
    assert_vtkio_readable(&path);

    let vtk = Vtk::import(&path).expect("vtkio reads the .vtp");
    let DataSet::PolyData { pieces, .. } = vtk.data else { panic!("not PolyData") };
    let Piece::Inline(piece) = &pieces[0] else { panic!("piece not inline") };
    assert_eq!(f64s(&piece.points), vertices.iter().flatten().copied().collect::<Vec<_>>());
    assert_eq!(piece.num_polys(), 2);
    assert_eq!((piece.num_verts(), piece.num_lines(), piece.num_strips()), (0, 0, 0));
    match piece.polys.clone().unwrap() {
        VertexNumbers::XML { connectivity, offsets } => {
            assert_eq!(connectivity, vec![0, 1, 2, 0, 2, 3]);
            assert_eq!(offsets, vec![3, 6]);
        }
        other => panic!("unexpected layout {other:?}"),
    }
    let arrays = point_arrays(&piece.data.cell);
    assert_eq!(arrays.len(), 3);
    assert_eq!(f64s(&arrays["pressure"].1), vec![1250.0, 2.5]);
    assert_eq!(arrays["force"].0, 3);
    assert_eq!(f64s(&arrays["force"].1), vec![1.0, 2.0, 3.0, -4.0, 5.0, -6.0]);
    assert_eq!(arrays["face"].1, IOBuffer::I32(vec![3, 4]));
    assert!(piece.data.point.is_empty());
}

#[test]
fn mismatched_lengths_are_errors_naming_the_array() {
    let dir = scratch("bad");
    let path = dir.join("p.vtu");
    let bad = [DataArray::scalars("overlap", vec![1.0, 2.0])];
    let err = write_particles_vtu(&path, &POINTS, &RADIUS, &bad).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, MeasureError::LengthMismatch { got: 2, expected: 3, .. }), "{err:?}");
    assert!(msg.contains("`overlap`") && msg.contains('2') && msg.contains('3'), "{msg}");
    assert_eq!(msg, "array `overlap` has 2 values but 3 are needed (one per point)");

    let err = write_particles_vtu(&path, &POINTS, &RADIUS[..2], &[]).unwrap_err();
    assert_eq!(err.to_string(), "array `radius` has 2 values but 3 are needed (one per point)");

    let err = write_mesh_vtp(
        dir.join("m.vtp"),
        &[[0.0; 3]; 3],
        &[[0, 1, 2]],
        &[DataArray::vectors("force", vec![[0.0; 3]; 4])],
    )
    .unwrap_err();
    assert_eq!(err.to_string(), "array `force` has 4 values but 1 are needed (one per triangle)");
    assert_eq!(others(&dir, &[]), Vec::<String>::new(), "nothing written on error");
}

#[test]
fn other_invalid_input_is_rejected() {
    let dir = scratch("invalid");
    let err = write_mesh_vtp(dir.join("m.vtp"), &[[0.0; 3]; 3], &[[0, 1, 2], [1, 2, 3]], &[]).unwrap_err();
    assert_eq!(err.to_string(), "triangle 1 refers to vertex 3, but the mesh has 3 vertices");
    let err = write_particles_vtu(
        dir.join("p.vtu"),
        &POINTS,
        &RADIUS,
        &[DataArray::scalars("radius", vec![0.0; 3])],
    )
    .unwrap_err();
    assert!(matches!(err, MeasureError::DuplicateName(ref n) if n == "radius"), "{err:?}");
    let twice = [DataArray::ints("a", vec![0; 3]), DataArray::scalars("a", vec![0.0; 3])];
    let err = write_particles_vtu(dir.join("p.vtu"), &POINTS, &RADIUS, &twice).unwrap_err();
    assert!(matches!(err, MeasureError::DuplicateName(ref n) if n == "a"), "{err:?}");
    let err = write_particles_vtu(dir.join("p.vtu"), &POINTS, &RADIUS, &[DataArray::ints("", vec![0; 3])])
        .unwrap_err();
    assert!(matches!(err, MeasureError::BadName(_)), "{err:?}");
    // A folder that does not exist: an I/O error naming the path, no temporary left behind.
    let missing = dir.join("no-such-folder").join("p.vtu");
    let err = write_particles_vtu(&missing, &POINTS, &RADIUS, &[]).unwrap_err();
    assert!(matches!(err, MeasureError::Io { .. }), "{err:?}");
    assert!(err.to_string().contains("no-such-folder"), "{err}");
    assert_eq!(others(&dir, &[]), Vec::<String>::new());
}

#[test]
fn rewrite_replaces_and_failed_write_keeps_the_old_file() {
    let dir = scratch("rewrite");
    let path = dir.join("p.vtu");
    write_particles_vtu(&path, &POINTS, &RADIUS, &[]).unwrap();
    let first = std::fs::read(&path).unwrap();
    write_particles_vtu(&path, &POINTS[..1], &RADIUS[..1], &[]).unwrap();
    let second = std::fs::read(&path).unwrap();
    assert_ne!(first, second);
    assert!(String::from_utf8_lossy(&second).contains("NumberOfPoints=\"1\""));
    assert!(write_particles_vtu(&path, &POINTS, &RADIUS[..1], &[]).is_err());
    assert_eq!(std::fs::read(&path).unwrap(), second);
    assert_eq!(others(&dir, &["p.vtu"]), Vec::<String>::new());
}

/// Pulls `key="value"` out of one element's text.
fn attr(element: &str, key: &str) -> String {
    let k = format!(" {key}=\"");
    let s = element.find(&k).unwrap_or_else(|| panic!("no {key} in {element}")) + k.len();
    element[s..s + element[s..].find('"').unwrap()].to_string()
}

#[test]
fn pvd_lists_files_and_times() {
    let dir = scratch("pvd");
    let path = dir.join("run.pvd");
    let mut pvd = Pvd::new(&path);
    pvd.add(0.0, "particles_0000.vtu", 0);
    pvd.add(1.25e-3, "particles_0001.vtu", 0);
    pvd.write().unwrap();
    let text = std::fs::read_to_string(&path).unwrap();

    // Well formed: declaration, one root, one Collection, self-closed DataSets, nothing else.
    let lines: Vec<&str> = text.lines().map(str::trim).collect();
    assert_eq!(lines[0], "<?xml version=\"1.0\"?>");
    assert!(lines[1].starts_with("<VTKFile type=\"Collection\""), "{}", lines[1]);
    assert_eq!(lines[2], "<Collection>");
    assert_eq!(lines[lines.len() - 2..], ["</Collection>", "</VTKFile>"]);
    let sets: Vec<&str> = lines[3..lines.len() - 2].to_vec();
    assert_eq!(sets.len(), 2, "{text}");
    for s in &sets {
        assert!(s.starts_with("<DataSet ") && s.ends_with("/>"), "{s}");
        assert_eq!(s.matches('"').count() % 2, 0);
    }
    let times: Vec<f64> = sets.iter().map(|s| attr(s, "timestep").parse().unwrap()).collect();
    let files: Vec<String> = sets.iter().map(|s| attr(s, "file")).collect();
    assert_eq!(times, vec![0.0, 1.25e-3]);
    assert_eq!(files, ["particles_0000.vtu", "particles_0001.vtu"]);
    assert!(sets.iter().all(|s| attr(s, "part") == "0"));

    // Rewritten whole on the next write; no temporaries left.
    pvd.add(2.5e-3, "tool_0002.vtp", 1);
    pvd.write().unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(text.matches("<DataSet ").count(), 3);
    assert!(text.contains("timestep=\"2.5e-3\" group=\"\" part=\"1\" file=\"tool_0002.vtp\""), "{text}");
    assert_eq!(others(&dir, &["run.pvd"]), Vec::<String>::new());

    // A time that is not finite is refused and the file on disk stays as it was.
    pvd.add(f64::NAN, "x.vtu", 0);
    assert!(pvd.write().is_err());
    assert_eq!(std::fs::read_to_string(&path).unwrap(), text);
}

#[test]
fn a_real_frame_sequence() {
    // What a run writes: frames of particles and a tool, listed in a .pvd after each frame.
    let dir = scratch("frames");
    let mut pvd = Pvd::new(dir.join("frames.pvd"));
    for k in 0..3u32 {
        let x = f64::from(k) * 0.01;
        let p = format!("particles_{k:04}.vtu");
        let t = format!("tool_{k:04}.vtp");
        let pts: Vec<[f64; 3]> = (0..50).map(|i| [f64::from(i) * 0.02 + x, 0.0, 0.1]).collect();
        write_particles_vtu(dir.join(&p), &pts, &vec![0.01; 50], &[]).unwrap();
        write_mesh_vtp(dir.join(&t), &[[x, 0.0, 0.0], [x, 1.0, 0.0], [x, 0.0, 1.0]], &[[0, 1, 2]], &[])
            .unwrap();
        pvd.add(f64::from(k) * 0.1, p, 0);
        pvd.add(f64::from(k) * 0.1, t, 1);
        pvd.write().unwrap();
    }
    assert_eq!(pvd.entries().len(), 6);
    let files = others(&dir, &[]);
    assert_eq!(files.len(), 7, "{files:?}");
    for e in pvd.entries() {
        let (_, arrays) = read_by_offsets(&dir.join(&e.file));
        assert!(arrays.iter().any(|a| a.name == "Points"));
    }
}
