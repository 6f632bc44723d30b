//! Reading and writing meshes: STL (ASCII and binary, via `stl_io`) and OBJ (via `tobj`).
//!
//! Loading reads the triangles, applies the unit scale, rejects non-finite coordinates, welds
//! coincident vertices (an STL stores three separate vertices per facet) and then runs
//! [`crate::validate_and_clean`].

use std::io::{BufReader, Cursor, Write};
use std::path::Path;

use glam::DVec3;

use crate::error::GeometryError;
use crate::mesh::TriMesh;
use crate::validate::{check_finite, validate_and_clean, MeshFormat, MeshReport};

/// How to load a mesh file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoadOptions {
    /// Multiplies every coordinate (1e-3 for a CAD file in millimetres). Must be finite and > 0.
    pub scale: f64,
    /// Vertices closer than this fraction of the bounding-box diagonal are merged (default
    /// 1e-6: about 16 f32 rounding steps, far below any tool feature).
    pub weld_tolerance: f64,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions { scale: 1.0, weld_tolerance: 1e-6 }
    }
}

/// Loads an STL (ASCII or binary) or OBJ file, chosen by the extension (case-insensitive),
/// with coordinates taken as metres.
pub fn load(path: impl AsRef<Path>) -> Result<(TriMesh, MeshReport), GeometryError> {
    load_with(path, &LoadOptions::default())
}

/// As [`load`], multiplying every coordinate by `scale` (1e-3 for a file in millimetres).
pub fn load_scaled(path: impl AsRef<Path>, scale: f64) -> Result<(TriMesh, MeshReport), GeometryError> {
    load_with(path, &LoadOptions { scale, ..LoadOptions::default() })
}

/// As [`load`], with explicit options.
pub fn load_with(
    path: impl AsRef<Path>,
    options: &LoadOptions,
) -> Result<(TriMesh, MeshReport), GeometryError> {
    let path = path.as_ref();
    let name = path.display().to_string();
    if !(options.scale.is_finite() && options.scale > 0.0) {
        return Err(GeometryError::param(
            "unit scale",
            format!("{name}: scale {} must be a finite number > 0 (1e-3 for millimetres)", options.scale),
        ));
    }
    let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    let format = match ext.as_str() {
        "stl" => None,
        "obj" => Some(MeshFormat::Obj),
        _ => return Err(GeometryError::UnsupportedFormat { source_name: name, extension: ext }),
    };
    let bytes =
        std::fs::read(path).map_err(|error| GeometryError::Read { source_name: name.clone(), error })?;
    let (mesh, format, locate): (TriMesh, MeshFormat, fn(usize) -> String) = match format {
        Some(MeshFormat::Obj) => {
            (read_obj(&bytes, &name)?, MeshFormat::Obj, |i| format!("position {i} of the OBJ"))
        }
        _ => {
            let (m, f) = read_stl(&bytes, &name)?;
            (m, f, |i| format!("facet {}, corner {}", i / 3, i % 3))
        }
    };
    let (mesh, mut report) = finish(mesh, &name, format, options, locate)?;
    if format == MeshFormat::StlBinary {
        let n = mesh_declared(&bytes);
        if bytes.len() as u64 > 84 + 50 * n {
            report.warnings.insert(
                0,
                format!(
                    "{name}: {} bytes after the {n} declared triangles were ignored (the header's count \
                     may be wrong; re-export if triangles are missing)",
                    bytes.len() as u64 - 84 - 50 * n
                ),
            );
        }
    }
    Ok((mesh, report))
}

fn mesh_declared(bytes: &[u8]) -> u64 {
    bytes.get(80..84).map_or(0, |b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as u64)
}

/// Parses STL bytes (ASCII or binary) into an unwelded triangle soup, coordinates as stored.
pub fn parse_stl(bytes: &[u8], source_name: &str) -> Result<(TriMesh, MeshFormat), GeometryError> {
    read_stl(bytes, source_name)
}

fn finish(
    mut mesh: TriMesh,
    name: &str,
    format: MeshFormat,
    options: &LoadOptions,
    locate: fn(usize) -> String,
) -> Result<(TriMesh, MeshReport), GeometryError> {
    check_finite(&mesh, name, &locate)?;
    if mesh.triangles.is_empty() {
        return Err(GeometryError::NoTriangles { source_name: name.to_string() });
    }
    if options.scale != 1.0 {
        mesh.scale(options.scale);
    }
    let input_vertices = mesh.vertices.len();
    let input_triangles = mesh.triangles.len();
    let tol = options.weld_tolerance.max(0.0) * mesh.diagonal();
    let welded = mesh.weld(tol);
    let mut report = validate_and_clean(&mut mesh, name)?;
    report.format = format;
    report.scale = options.scale;
    report.input_vertices = input_vertices;
    report.input_triangles = input_triangles;
    report.welded_vertices = welded;
    Ok((mesh, report))
}

fn is_ascii_stl_start(bytes: &[u8]) -> bool {
    let trimmed: &[u8] = {
        let b = bytes.strip_prefix(&[0xEF, 0xBB, 0xBF][..]).unwrap_or(bytes);
        let start = b.iter().position(|c| !c.is_ascii_whitespace()).unwrap_or(b.len());
        &b[start..]
    };
    trimmed.len() >= 5 && trimmed[..5].eq_ignore_ascii_case(b"solid")
}

fn read_stl(bytes: &[u8], name: &str) -> Result<(TriMesh, MeshFormat), GeometryError> {
    let len = bytes.len() as u64;
    if len == 0 {
        return Err(GeometryError::EmptyFile { source_name: name.to_string() });
    }
    let declared = if bytes.len() >= 84 {
        Some(u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64)
    } else {
        None
    };
    let expected = declared.map(|n| 84 + 50 * n);
    // Binary when the size matches the declared count exactly (CAD programs often start binary
    // headers with "solid" too); ASCII when it starts with "solid"; otherwise binary.
    // A NUL byte never occurs in a text STL but nearly always in a binary one.
    let binary = match expected {
        Some(e) if e == len => true,
        _ => !is_ascii_stl_start(bytes) || bytes.contains(&0),
    };
    if binary {
        let (Some(declared), Some(expected)) = (declared, expected) else {
            return Err(GeometryError::NotStl { source_name: name.to_string(), actual: len });
        };
        if len < expected {
            return Err(GeometryError::TruncatedStl {
                source_name: name.to_string(),
                declared,
                expected,
                actual: len,
            });
        }
        // stl_io picks ASCII for any file starting with "solid "; hide such a header from it.
        let mut data = bytes[..expected as usize].to_vec();
        data[..5].copy_from_slice(b"BINRY");
        let mesh = soup_from_reader(&data, name, declared as usize)?;
        Ok((mesh, MeshFormat::StlBinary))
    } else {
        // A file may hold several solids ("solid a … endsolid a solid b …"); stl_io reads one,
        // and wants its first line to be exactly "solid <name>": feed it one block at a time.
        let mut mesh = TriMesh::default();
        let mut facets = 0;
        for block in ascii_solid_blocks(bytes) {
            let mut data = b"solid tilth\n".to_vec();
            data.extend_from_slice(block);
            let part = soup_from_reader(&data, name, 0).map_err(|e| match e {
                GeometryError::StlParse { source_name, facet, message } => {
                    GeometryError::StlParse { source_name, facet: facet + facets, message }
                }
                other => other,
            })?;
            facets += part.triangles.len();
            mesh.merge(&part);
        }
        Ok((mesh, MeshFormat::StlAscii))
    }
}

/// The bodies (after each "solid …" line) of the solids in an ASCII STL.
fn ascii_solid_blocks(bytes: &[u8]) -> Vec<&[u8]> {
    let mut starts = Vec::new(); // (start of the solid line, start of its body)
    let mut pos = 0;
    while pos < bytes.len() {
        let end = bytes[pos..].iter().position(|&c| c == b'\n').map_or(bytes.len(), |i| pos + i + 1);
        let line = &bytes[pos..end];
        let t = line.iter().position(|c| !c.is_ascii_whitespace() && !matches!(c, 0xEF | 0xBB | 0xBF));
        if let Some(t) = t {
            let word = &line[t..];
            let is_solid = word.len() >= 5
                && word[..5].eq_ignore_ascii_case(b"solid")
                && (word.len() == 5 || word[5].is_ascii_whitespace());
            if is_solid {
                starts.push((pos, end));
            }
        }
        pos = end;
    }
    if starts.is_empty() {
        return vec![bytes];
    }
    (0..starts.len())
        .map(|k| {
            let stop = starts.get(k + 1).map_or(bytes.len(), |s| s.0);
            &bytes[starts[k].1..stop]
        })
        .collect()
}

fn soup_from_reader(data: &[u8], name: &str, capacity: usize) -> Result<TriMesh, GeometryError> {
    let mut cursor = Cursor::new(data);
    let reader = stl_io::create_stl_reader(&mut cursor).map_err(|e| GeometryError::StlParse {
        source_name: name.to_string(),
        facet: 0,
        message: e.to_string(),
    })?;
    let cap = capacity.min(1 << 24);
    let mut mesh = TriMesh { vertices: Vec::with_capacity(cap * 3), triangles: Vec::with_capacity(cap) };
    for (facet, tri) in reader.enumerate() {
        let tri = tri.map_err(|e| GeometryError::StlParse {
            source_name: name.to_string(),
            facet,
            message: e.to_string(),
        })?;
        let base = mesh.vertices.len() as u32;
        for v in tri.vertices {
            mesh.vertices.push(DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64));
        }
        mesh.triangles.push([base, base + 1, base + 2]);
    }
    Ok(mesh)
}

fn read_obj(bytes: &[u8], name: &str) -> Result<TriMesh, GeometryError> {
    if bytes.is_empty() {
        return Err(GeometryError::EmptyFile { source_name: name.to_string() });
    }
    // Non-finite positions are reported with their line, in the file's own numbering.
    let text = String::from_utf8_lossy(bytes);
    let mut vcount = 0usize;
    for (lineno, line) in text.lines().enumerate() {
        let mut it = line.split_whitespace();
        if it.next() != Some("v") {
            continue;
        }
        vcount += 1;
        let coords: Vec<f64> = it.take(3).filter_map(|t| t.parse::<f64>().ok()).collect();
        if coords.len() == 3 && coords.iter().any(|c| !c.is_finite()) {
            return Err(GeometryError::NonFiniteVertex {
                source_name: name.to_string(),
                vertex: vcount - 1,
                location: format!("OBJ vertex {} on line {}", vcount, lineno + 1),
                x: coords[0],
                y: coords[1],
                z: coords[2],
            });
        }
    }
    // `..Default::default()` keeps this compiling if another crate turns on tobj's optional
    // `merging`/`reordering` fields.
    #[allow(clippy::needless_update)]
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let mut reader = BufReader::new(Cursor::new(bytes));
    let (models, _materials) =
        tobj::load_obj_buf(&mut reader, &opts, |_| Err(tobj::LoadError::OpenFileFailed))
            .map_err(|e| GeometryError::ObjParse { source_name: name.to_string(), message: e.to_string() })?;
    let mut mesh = TriMesh::default();
    for m in &models {
        let base = mesh.vertices.len() as u32;
        let p = &m.mesh.positions;
        for c in p.chunks_exact(3) {
            mesh.vertices.push(DVec3::new(c[0], c[1], c[2]));
        }
        let nv = (p.len() / 3) as u32;
        for t in m.mesh.indices.chunks_exact(3) {
            if t.iter().any(|&i| i >= nv) {
                return Err(GeometryError::ObjParse {
                    source_name: name.to_string(),
                    message: format!("model '{}' has a face index beyond its {} positions", m.name, nv),
                });
            }
            mesh.triangles.push([base + t[0], base + t[1], base + t[2]]);
        }
    }
    Ok(mesh)
}

fn stl_triangles(mesh: &TriMesh) -> Result<Vec<stl_io::Triangle>, GeometryError> {
    crate::validate::check_indices(mesh, crate::validate::IN_MEMORY)?;
    Ok((0..mesh.triangles.len())
        .map(|i| {
            let n = mesh.normal(i);
            let [a, b, c] = mesh.triangle(i);
            let f = |v: DVec3| stl_io::Vertex::new([v.x as f32, v.y as f32, v.z as f32]);
            stl_io::Triangle {
                normal: stl_io::Normal::new([n.x as f32, n.y as f32, n.z as f32]),
                vertices: [f(a), f(b), f(c)],
            }
        })
        .collect())
}

/// Writes a binary STL (coordinates in metres, stored as f32).
pub fn write_stl_binary(path: impl AsRef<Path>, mesh: &TriMesh) -> Result<(), GeometryError> {
    let path = path.as_ref();
    let tris = stl_triangles(mesh)?;
    let werr = |error| GeometryError::Write { path: path.display().to_string(), error };
    let mut file = std::fs::File::create(path).map_err(werr)?;
    stl_io::write_stl(&mut file, tris.iter()).map_err(werr)?;
    file.sync_all().map_err(werr)
}

/// Writes an ASCII STL (coordinates in metres, printed as the shortest text that reads back
/// to the same f32).
pub fn write_stl_ascii(path: impl AsRef<Path>, mesh: &TriMesh) -> Result<(), GeometryError> {
    let path = path.as_ref();
    let tris = stl_triangles(mesh)?;
    let werr = |error| GeometryError::Write { path: path.display().to_string(), error };
    let file = std::fs::File::create(path).map_err(werr)?;
    let mut w = std::io::BufWriter::new(file);
    let mut body = String::with_capacity(tris.len() * 200);
    body.push_str("solid tilth\n");
    for t in &tris {
        let n = t.normal;
        body.push_str(&format!("  facet normal {:e} {:e} {:e}\n    outer loop\n", n[0], n[1], n[2]));
        for v in &t.vertices {
            body.push_str(&format!("      vertex {:e} {:e} {:e}\n", v[0], v[1], v[2]));
        }
        body.push_str("    endloop\n  endfacet\n");
    }
    body.push_str("endsolid tilth\n");
    w.write_all(body.as_bytes()).map_err(werr)?;
    w.flush().map_err(werr)
}
