//! VTK XML writers for ParaView: particles (`.vtu`), meshes (`.vtp`) and `.pvd` collections.
//!
//! Layout of every data file: an XML header whose `DataArray`s are all
//! `format="appended"`, followed by one `<AppendedData encoding="raw">` block holding, for
//! each array in header order, a little-endian `u64` byte count and the array's bytes
//! (`header_type="UInt64"`, `byte_order="LittleEndian"`). No compression, no base64: files
//! are about as small as the numbers themselves and are written at disk speed.
//!
//! Particles are an UnstructuredGrid with one `VTK_VERTEX` cell per particle, so ParaView
//! shows them as points at once; the `radius` point array is always written (it is the
//! active scalar), so a Glyph filter (sphere, scale array `radius`, scale factor 2) draws
//! them at their real size. Meshes are PolyData triangles.

use std::collections::HashSet;
use std::fmt::Write as _;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use glam::DVec3;

use crate::fsutil::write_atomic_with;
use crate::MeasureError;

/// The values of one named array: one entry per point (or per cell).
#[derive(Clone, Debug, PartialEq)]
pub enum DataValues {
    /// One `f64` per entry (`Float64`, 1 component).
    Scalars(Vec<f64>),
    /// Three `f64` per entry (`Float64`, 3 components).
    Vectors(Vec<[f64; 3]>),
    /// One `i32` per entry (`Int32`, 1 component): ids, materials, flags.
    Ints(Vec<i32>),
}

impl DataValues {
    /// Number of entries (points or cells), not of numbers.
    pub fn len(&self) -> usize {
        match self {
            DataValues::Scalars(v) => v.len(),
            DataValues::Vectors(v) => v.len(),
            DataValues::Ints(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A named point or cell array.
#[derive(Clone, Debug, PartialEq)]
pub struct DataArray {
    pub name: String,
    pub values: DataValues,
}

impl DataArray {
    pub fn scalars(name: impl Into<String>, values: Vec<f64>) -> Self {
        DataArray { name: name.into(), values: DataValues::Scalars(values) }
    }

    pub fn vectors(name: impl Into<String>, values: Vec<[f64; 3]>) -> Self {
        DataArray { name: name.into(), values: DataValues::Vectors(values) }
    }

    pub fn ints(name: impl Into<String>, values: Vec<i32>) -> Self {
        DataArray { name: name.into(), values: DataValues::Ints(values) }
    }

    /// A vector array from glam vectors (as the engine stores velocities, forces, …).
    pub fn vectors_from_dvec3(name: impl Into<String>, values: &[DVec3]) -> Self {
        Self::vectors(name, dvec3_to_arrays(values))
    }

    /// Number of entries (points or cells).
    pub fn len(&self) -> usize {
        self.values.len()
    }

    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }
}

/// Copies glam vectors into plain arrays (for `points` / `vertices` arguments).
pub fn dvec3_to_arrays(values: &[DVec3]) -> Vec<[f64; 3]> {
    values.iter().map(|v| v.to_array()).collect()
}

/// VTK cell type of a single point.
const VTK_VERTEX: u8 = 1;

/// Writes particles as a VTK UnstructuredGrid (`.vtu`): one `VTK_VERTEX` cell per point, the
/// point array `radius` first, then `point_data` in the given order.
///
/// Every array must have one entry per point and a distinct, non-empty name (`radius` is
/// taken); otherwise nothing is written and the error names the array. The file is written
/// to a temporary file and renamed over `path`.
pub fn write_particles_vtu(
    path: impl AsRef<Path>,
    points: &[[f64; 3]],
    radius: &[f64],
    point_data: &[DataArray],
) -> Result<(), MeasureError> {
    let path = path.as_ref();
    let n = points.len();
    check_len("radius", radius.len(), n, "point")?;
    check_arrays(point_data, n, "point", &["radius"])?;

    vertex_grid(
        path,
        points,
        "Scalars=\"radius\"",
        |doc| doc.array(8, "Float64", Some("radius"), 1, Block::F64(radius)),
        point_data,
    )
}

/// An UnstructuredGrid with one vertex cell per point. `active` names the active arrays
/// in the PointData tag; `own` writes the writer's own point arrays before the caller's.
fn vertex_grid<'a>(
    path: &Path,
    points: &'a [[f64; 3]],
    active: &str,
    own: impl FnOnce(&mut Doc<'a>),
    point_data: &'a [DataArray],
) -> Result<(), MeasureError> {
    let n = points.len();
    let mut doc = Doc::new("UnstructuredGrid");
    let _ = writeln!(doc.xml, "  <UnstructuredGrid>");
    let _ = writeln!(doc.xml, "    <Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">");
    let _ = writeln!(doc.xml, "      <PointData {active}>");
    own(&mut doc);
    for a in point_data {
        doc.data_array(8, a);
    }
    let _ = writeln!(doc.xml, "      </PointData>");
    let _ = writeln!(doc.xml, "      <Points>");
    doc.array(8, "Float64", Some("Points"), 3, Block::Vec3(points));
    let _ = writeln!(doc.xml, "      </Points>");
    let _ = writeln!(doc.xml, "      <Cells>");
    doc.array(8, "Int64", Some("connectivity"), 1, Block::Iota64 { first: 0, count: n });
    doc.array(8, "Int64", Some("offsets"), 1, Block::Iota64 { first: 1, count: n });
    doc.array(8, "UInt8", Some("types"), 1, Block::U8Const { value: VTK_VERTEX, count: n });
    let _ = writeln!(doc.xml, "      </Cells>");
    let _ = writeln!(doc.xml, "    </Piece>");
    let _ = writeln!(doc.xml, "  </UnstructuredGrid>");
    doc.write(path)
}

/// Writes a triangle mesh as VTK PolyData (`.vtp`), with one entry per triangle in every
/// `cell_data` array.
///
/// Triangles index `vertices` from 0; an index past the end, an array of the wrong length
/// or a repeated name is an error and nothing is written.
pub fn write_mesh_vtp(
    path: impl AsRef<Path>,
    vertices: &[[f64; 3]],
    triangles: &[[u32; 3]],
    cell_data: &[DataArray],
) -> Result<(), MeasureError> {
    let path = path.as_ref();
    let nv = vertices.len();
    let nt = triangles.len();
    for (t, tri) in triangles.iter().enumerate() {
        if let Some(&vertex) = tri.iter().find(|&&i| i as usize >= nv) {
            return Err(MeasureError::BadIndex { triangle: t, vertex, vertices: nv });
        }
    }
    check_arrays(cell_data, nt, "triangle", &[])?;

    let mut doc = Doc::new("PolyData");
    let _ = writeln!(doc.xml, "  <PolyData>");
    let _ = writeln!(
        doc.xml,
        "    <Piece NumberOfPoints=\"{nv}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" \
         NumberOfStrips=\"0\" NumberOfPolys=\"{nt}\">"
    );
    if !cell_data.is_empty() {
        let _ = writeln!(doc.xml, "      <CellData>");
        for a in cell_data {
            doc.data_array(8, a);
        }
        let _ = writeln!(doc.xml, "      </CellData>");
    }
    let _ = writeln!(doc.xml, "      <Points>");
    doc.array(8, "Float64", Some("Points"), 3, Block::Vec3(vertices));
    let _ = writeln!(doc.xml, "      </Points>");
    let _ = writeln!(doc.xml, "      <Polys>");
    doc.array(8, "Int64", Some("connectivity"), 1, Block::Triangles(triangles));
    doc.array(8, "Int64", Some("offsets"), 1, Block::Step64 { step: 3, count: nt });
    let _ = writeln!(doc.xml, "      </Polys>");
    let _ = writeln!(doc.xml, "    </Piece>");
    let _ = writeln!(doc.xml, "  </PolyData>");
    doc.write(path)
}

/// Writes capsules (residue segments) as a VTK UnstructuredGrid (`.vtu`) of one
/// `VTK_VERTEX` cell per capsule at its centre, for glyphs: point arrays `axis` (unit,
/// 3 components, the active vectors), `length` (overall, cap to cap), `radius` (the active
/// scalars), then `point_data` in the given order (velocity, angular velocity, id, tracer
/// flag, …).
///
/// In ParaView a Glyph of type Arrow oriented by `velocity` draws the residue's motion; a
/// Glyph of type Cylinder oriented by `axis` (ParaView's cylinder source lies along y, so
/// rotate it by 90° about z in the glyph transform) scaled by `length` draws the segments.
/// [`write_capsule_surfaces_vtp`] draws the true shapes instead.
///
/// Every array must have one entry per capsule and a distinct name (`axis`, `length` and
/// `radius` are taken); axes must be unit vectors (to 1e-6), radii positive and lengths at
/// least twice the radius. Otherwise nothing is written. Written atomically.
pub fn write_capsules_vtu(
    path: impl AsRef<Path>,
    centres: &[[f64; 3]],
    axes: &[[f64; 3]],
    lengths: &[f64],
    radii: &[f64],
    point_data: &[DataArray],
) -> Result<(), MeasureError> {
    let path = path.as_ref();
    let n = centres.len();
    check_len("axis", axes.len(), n, "capsule")?;
    check_len("length", lengths.len(), n, "capsule")?;
    check_len("radius", radii.len(), n, "capsule")?;
    check_arrays(point_data, n, "capsule", &["axis", "length", "radius"])?;
    for k in 0..n {
        let (c, a, l, r) = (centres[k], axes[k], lengths[k], radii[k]);
        let norm = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        let finite = c.iter().chain(&a).all(|v| v.is_finite());
        let ok =
            finite && (norm - 1.0).abs() <= 1e-6 && r > 0.0 && r.is_finite() && l >= 2.0 * r && l.is_finite();
        if !ok {
            return Err(MeasureError::Invalid(format!(
                "{}: capsule {k} has centre {c:?}, axis {a:?} (|axis| = {norm}), length {l}, radius {r}: \
                 a unit axis, a positive radius and a length of at least two radii are needed",
                path.display()
            )));
        }
    }

    vertex_grid(
        path,
        centres,
        "Scalars=\"radius\" Vectors=\"axis\"",
        |doc| {
            doc.array(8, "Float64", Some("axis"), 3, Block::Vec3(axes));
            doc.array(8, "Float64", Some("length"), 1, Block::F64(lengths));
            doc.array(8, "Float64", Some("radius"), 1, Block::F64(radii));
        },
        point_data,
    )
}

/// Tessellates the capsule of radius `r` around segment `p`–`q`: `segments` vertices around
/// the axis (at least 3), `max(1, segments / 4)` latitude rings per hemispherical cap (so
/// the steps along and around are about equal), a pole at each end. The surface is closed
/// and every triangle faces outward (counter-clockwise seen from outside); every vertex
/// lies at distance `r` from the segment. A zero-length segment gives a sphere (the two
/// equators are one ring). Returns vertices and triangles indexing them from 0.
///
/// Vertex count `2 + m·segments` and triangle count `2·m·segments`, with `m = 2·rings`
/// rings (`2·rings − 1` for a sphere).
pub fn capsule_mesh(p: [f64; 3], q: [f64; 3], r: f64, segments: usize) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let (pv, qv) = (DVec3::from(p), DVec3::from(q));
    let d = qv - pv;
    let e = if d.length() > 0.0 { d / d.length() } else { DVec3::Z };
    let (n1, n2) = e.any_orthonormal_pair();
    let rings = (segments / 4).max(1);
    let sphere = d.length() == 0.0;
    let around: Vec<DVec3> = (0..segments)
        .map(|j| {
            let th = std::f64::consts::TAU * j as f64 / segments as f64;
            n1 * th.cos() + n2 * th.sin()
        })
        .collect();
    let mut v: Vec<[f64; 3]> = vec![(pv - r * e).to_array()];
    // rings from the P pole to the Q pole: polar angle φ measured from each cap's pole
    let ring = |centre: DVec3, axial: f64, radial: f64, v: &mut Vec<[f64; 3]>| {
        for a in &around {
            v.push((centre + axial * e + radial * *a).to_array());
        }
    };
    let phi = |k: usize| std::f64::consts::FRAC_PI_2 * k as f64 / rings as f64;
    for k in 1..=rings {
        // the equator (k = rings) sits exactly on the end cross-section
        let (c, s) = if k == rings { (0.0, 1.0) } else { (phi(k).cos(), phi(k).sin()) };
        ring(pv, -r * c, r * s, &mut v);
    }
    for k in (1..=rings).rev() {
        if sphere && k == rings {
            continue;
        }
        let (c, s) = if k == rings { (0.0, 1.0) } else { (phi(k).cos(), phi(k).sin()) };
        ring(qv, r * c, r * s, &mut v);
    }
    v.push((qv + r * e).to_array());
    let m = if sphere { 2 * rings - 1 } else { 2 * rings };
    let seg = segments as u32;
    let at = |k: usize, j: usize| 1 + (k * segments + j % segments) as u32;
    let mut t = Vec::with_capacity(2 * m * segments);
    for j in 0..segments {
        t.push([0, at(0, j + 1), at(0, j)]);
    }
    for k in 0..m - 1 {
        for j in 0..segments {
            t.push([at(k, j), at(k, j + 1), at(k + 1, j)]);
            t.push([at(k, j + 1), at(k + 1, j + 1), at(k + 1, j)]);
        }
    }
    let top = 1 + m as u32 * seg;
    for j in 0..segments {
        t.push([top, at(m - 1, j), at(m - 1, j + 1)]);
    }
    (v, t)
}

/// Writes capsules as their tessellated surfaces (cylinder plus two hemispherical caps,
/// [`capsule_mesh`] with `segments` around, 12 is plenty for a view) in one VTK PolyData
/// (`.vtp`), so ParaView shows the residue as it is without any filter.
///
/// `cell_data` has one entry per capsule; each entry is given to all of that capsule's
/// triangles. A cell array `capsule` (the capsule's index) is always added, so a Threshold
/// picks single segments out. Errors as [`write_capsules_vtu`] for lengths and names, and
/// for a non-finite end, a radius that is not positive, or fewer than 3 or more than 1024
/// segments; nothing is written then.
pub fn write_capsule_surfaces_vtp(
    path: impl AsRef<Path>,
    p: &[[f64; 3]],
    q: &[[f64; 3]],
    radii: &[f64],
    cell_data: &[DataArray],
    segments: usize,
) -> Result<(), MeasureError> {
    let path = path.as_ref();
    let n = p.len();
    check_len("q", q.len(), n, "capsule")?;
    check_len("radius", radii.len(), n, "capsule")?;
    check_arrays(cell_data, n, "capsule", &["capsule"])?;
    if !(3..=1024).contains(&segments) {
        return Err(MeasureError::Invalid(format!(
            "{}: {segments} segments around a capsule: 3 to 1024 are possible",
            path.display()
        )));
    }
    for k in 0..n {
        let r = radii[k];
        if !(p[k].iter().chain(&q[k]).all(|v| v.is_finite()) && r > 0.0 && r.is_finite()) {
            return Err(MeasureError::Invalid(format!(
                "{}: capsule {k} has ends {:?}, {:?} and radius {r}",
                path.display(),
                p[k],
                q[k]
            )));
        }
    }
    let per_vertex = 2 + 2 * (segments / 4).max(1) * segments;
    if (n as u64) * (per_vertex as u64) >= u64::from(u32::MAX) {
        return Err(MeasureError::Invalid(format!("{}: {n} capsules are too many vertices", path.display())));
    }
    let mut vertices = Vec::with_capacity(n * per_vertex);
    let mut triangles = Vec::with_capacity(n * 2 * (per_vertex - 2));
    let mut owner: Vec<usize> = Vec::with_capacity(triangles.capacity());
    for k in 0..n {
        let (v, t) = capsule_mesh(p[k], q[k], radii[k], segments);
        let base = vertices.len() as u32;
        vertices.extend(v);
        triangles.extend(t.iter().map(|tri| tri.map(|i| i + base)));
        owner.extend(std::iter::repeat(k).take(t.len()));
    }
    let mut arrays = Vec::with_capacity(cell_data.len() + 1);
    arrays.push(DataArray::ints("capsule", owner.iter().map(|&k| k as i32).collect()));
    for a in cell_data {
        let values = match &a.values {
            DataValues::Scalars(v) => DataValues::Scalars(owner.iter().map(|&k| v[k]).collect()),
            DataValues::Vectors(v) => DataValues::Vectors(owner.iter().map(|&k| v[k]).collect()),
            DataValues::Ints(v) => DataValues::Ints(owner.iter().map(|&k| v[k]).collect()),
        };
        arrays.push(DataArray { name: a.name.clone(), values });
    }
    write_mesh_vtp(path, &vertices, &triangles, &arrays)
}

/// One data set of a [`Pvd`] collection.
#[derive(Clone, Debug, PartialEq)]
pub struct PvdEntry {
    /// Simulated time, s.
    pub time: f64,
    /// The data file, relative to the folder of the `.pvd` file.
    pub file: String,
    /// Which part of the scene (e.g. 0 particles, 1 tool mesh): ParaView shows the parts of
    /// one time side by side as blocks of one data set.
    pub part: u32,
}

/// A ParaView `.pvd` collection: a list of (time, file, part) that opens as one time series.
///
/// `write` rewrites the whole file atomically, so calling it after every `add` keeps a
/// readable collection on disk however the run ends.
#[derive(Clone, Debug)]
pub struct Pvd {
    path: PathBuf,
    entries: Vec<PvdEntry>,
}

impl Pvd {
    /// A collection to be written at `path`; nothing is written until [`Pvd::write`].
    pub fn new(path: impl Into<PathBuf>) -> Self {
        Pvd { path: path.into(), entries: Vec::new() }
    }

    /// Adds a data set: `relative_file` is relative to the folder of the `.pvd` file.
    pub fn add(&mut self, time: f64, relative_file: impl Into<String>, part: u32) {
        self.entries.push(PvdEntry { time, file: relative_file.into(), part });
    }

    pub fn entries(&self) -> &[PvdEntry] {
        &self.entries
    }

    /// Reads back a collection written by [`Pvd::write`] (to continue a resumed run); a
    /// missing file gives an empty collection.
    pub fn load(path: impl Into<PathBuf>) -> Result<Self, MeasureError> {
        let path = path.into();
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Pvd::new(path)),
            Err(e) => return Err(MeasureError::io(&path, e)),
        };
        let attr = |line: &str, key: &str| -> Option<String> {
            let start = line.find(&format!("{key}=\""))? + key.len() + 2;
            let end = line[start..].find('"')? + start;
            Some(line[start..end].to_string())
        };
        let mut entries = Vec::new();
        for line in text.lines().filter(|l| l.trim_start().starts_with("<DataSet")) {
            let bad = || MeasureError::Invalid(format!("{}: unreadable entry {line:?}", path.display()));
            let time = attr(line, "timestep").and_then(|t| t.parse().ok()).ok_or_else(bad)?;
            let part = attr(line, "part").and_then(|t| t.parse().ok()).ok_or_else(bad)?;
            let file = attr(line, "file")
                .ok_or_else(bad)?
                .replace("&lt;", "<")
                .replace("&gt;", ">")
                .replace("&quot;", "\"")
                .replace("&amp;", "&");
            entries.push(PvdEntry { time, file, part });
        }
        Ok(Pvd { path, entries })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes the whole collection (temporary file, synced, renamed over the `.pvd`).
    pub fn write(&self) -> Result<(), MeasureError> {
        let mut xml = String::with_capacity(200 + 90 * self.entries.len());
        xml.push_str("<?xml version=\"1.0\"?>\n");
        xml.push_str("<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n");
        xml.push_str("  <Collection>\n");
        for e in &self.entries {
            if !e.time.is_finite() {
                return Err(MeasureError::Invalid(format!(
                    "{}: time {} of `{}` is not finite",
                    self.path.display(),
                    e.time,
                    e.file
                )));
            }
            if e.file.is_empty() || e.file.chars().any(char::is_control) {
                return Err(MeasureError::Invalid(format!(
                    "{}: data file name {:?} is empty or has control characters",
                    self.path.display(),
                    e.file
                )));
            }
            let _ = writeln!(
                xml,
                "    <DataSet timestep=\"{:e}\" group=\"\" part=\"{}\" file=\"{}\"/>",
                e.time,
                e.part,
                escape(&e.file)
            );
        }
        xml.push_str("  </Collection>\n</VTKFile>\n");
        write_atomic_with(&self.path, true, |w| w.write_all(xml.as_bytes()))
    }
}

fn check_len(name: &str, got: usize, expected: usize, per: &'static str) -> Result<(), MeasureError> {
    if got == expected {
        Ok(())
    } else {
        Err(MeasureError::LengthMismatch { name: name.to_string(), got, expected, per })
    }
}

fn check_arrays(
    arrays: &[DataArray],
    expected: usize,
    per: &'static str,
    reserved: &[&str],
) -> Result<(), MeasureError> {
    let mut names: HashSet<&str> = reserved.iter().copied().collect();
    for a in arrays {
        if a.name.trim().is_empty() || a.name.chars().any(char::is_control) {
            return Err(MeasureError::BadName(a.name.clone()));
        }
        if !names.insert(a.name.as_str()) {
            return Err(MeasureError::DuplicateName(a.name.clone()));
        }
        check_len(&a.name, a.len(), expected, per)?;
    }
    Ok(())
}

/// Escapes text for an XML attribute value.
fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// The bytes of one appended array, described without copying them.
enum Block<'a> {
    F64(&'a [f64]),
    Vec3(&'a [[f64; 3]]),
    I32(&'a [i32]),
    /// `first, first + 1, …` (`count` values) as i64.
    Iota64 {
        first: i64,
        count: usize,
    },
    /// `step, 2 step, …` (`count` values) as i64.
    Step64 {
        step: i64,
        count: usize,
    },
    U8Const {
        value: u8,
        count: usize,
    },
    /// Triangle corners as i64 connectivity.
    Triangles(&'a [[u32; 3]]),
}

impl Block<'_> {
    fn byte_len(&self) -> u64 {
        let n = match self {
            Block::F64(v) => v.len() * 8,
            Block::Vec3(v) => v.len() * 24,
            Block::I32(v) => v.len() * 4,
            Block::Iota64 { count, .. } | Block::Step64 { count, .. } => count * 8,
            Block::U8Const { count, .. } => *count,
            Block::Triangles(v) => v.len() * 24,
        };
        n as u64
    }

    fn write(&self, w: &mut impl Write) -> io::Result<()> {
        match self {
            Block::F64(v) => put(w, v.iter().map(|x| x.to_le_bytes())),
            Block::Vec3(v) => put(w, v.iter().flatten().map(|x| x.to_le_bytes())),
            Block::I32(v) => put(w, v.iter().map(|x| x.to_le_bytes())),
            Block::Iota64 { first, count } => put(w, (0..*count as i64).map(|i| (first + i).to_le_bytes())),
            Block::Step64 { step, count } => put(w, (1..=*count as i64).map(|i| (step * i).to_le_bytes())),
            Block::U8Const { value, count } => put(w, (0..*count).map(|_| [*value])),
            Block::Triangles(v) => put(w, v.iter().flatten().map(|&i| i64::from(i).to_le_bytes())),
        }
    }
}

/// Writes fixed-size byte groups through a local chunk (fewer, larger writes).
fn put<const N: usize>(w: &mut impl Write, items: impl Iterator<Item = [u8; N]>) -> io::Result<()> {
    const CHUNK: usize = 1 << 16;
    let mut buf = Vec::with_capacity(CHUNK + N);
    for item in items {
        buf.extend_from_slice(&item);
        if buf.len() >= CHUNK {
            w.write_all(&buf)?;
            buf.clear();
        }
    }
    w.write_all(&buf)
}

/// A VTK XML document being put together: header text plus the blocks it refers to.
struct Doc<'a> {
    xml: String,
    blocks: Vec<Block<'a>>,
    offset: u64,
}

impl<'a> Doc<'a> {
    fn new(kind: &str) -> Self {
        let mut xml = String::with_capacity(2048);
        xml.push_str("<?xml version=\"1.0\"?>\n");
        let _ = writeln!(
            xml,
            "<VTKFile type=\"{kind}\" version=\"1.0\" byte_order=\"LittleEndian\" \
             header_type=\"UInt64\">"
        );
        Doc { xml, blocks: Vec::new(), offset: 0 }
    }

    fn array(&mut self, indent: usize, ty: &str, name: Option<&str>, components: usize, block: Block<'a>) {
        let _ = write!(self.xml, "{:indent$}<DataArray type=\"{ty}\"", "");
        if let Some(name) = name {
            let _ = write!(self.xml, " Name=\"{}\"", escape(name));
        }
        if components != 1 {
            let _ = write!(self.xml, " NumberOfComponents=\"{components}\"");
        }
        let _ = writeln!(self.xml, " format=\"appended\" offset=\"{}\"/>", self.offset);
        self.offset += 8 + block.byte_len();
        self.blocks.push(block);
    }

    fn data_array(&mut self, indent: usize, a: &'a DataArray) {
        match &a.values {
            DataValues::Scalars(v) => self.array(indent, "Float64", Some(&a.name), 1, Block::F64(v)),
            DataValues::Vectors(v) => self.array(indent, "Float64", Some(&a.name), 3, Block::Vec3(v)),
            DataValues::Ints(v) => self.array(indent, "Int32", Some(&a.name), 1, Block::I32(v)),
        }
    }

    fn write(mut self, path: &Path) -> Result<(), MeasureError> {
        self.xml.push_str("  <AppendedData encoding=\"raw\">\n   _");
        let Doc { xml, blocks, .. } = self;
        write_atomic_with(path, false, |w| {
            w.write_all(xml.as_bytes())?;
            for b in &blocks {
                w.write_all(&b.byte_len().to_le_bytes())?;
                b.write(w)?;
            }
            w.write_all(b"\n  </AppendedData>\n</VTKFile>\n")
        })
    }
}

/// Reads back the `Float64` arrays of a VTK XML file written here (appended raw data, UInt64
/// block headers): array name → values (vectors flattened). Other types are skipped.
pub fn read_f64_arrays(
    path: impl AsRef<Path>,
) -> Result<std::collections::BTreeMap<String, Vec<f64>>, MeasureError> {
    read_arrays(path.as_ref(), "Float64", |c| f64::from_le_bytes(c.try_into().expect("8 bytes")), 8)
}

/// Reads back the `Int32` arrays (the `id` of the particle frames) of a VTK XML file
/// written here, as [`read_f64_arrays`] does the `Float64` ones.
pub fn read_i32_arrays(
    path: impl AsRef<Path>,
) -> Result<std::collections::BTreeMap<String, Vec<i32>>, MeasureError> {
    read_arrays(path.as_ref(), "Int32", |c| i32::from_le_bytes(c.try_into().expect("4 bytes")), 4)
}

fn read_arrays<T>(
    path: &Path,
    ty: &str,
    value: impl Fn(&[u8]) -> T,
    size: usize,
) -> Result<std::collections::BTreeMap<String, Vec<T>>, MeasureError> {
    let bytes = std::fs::read(path).map_err(|e| MeasureError::io(path, e))?;
    let bad = |what: &str| MeasureError::Invalid(format!("{}: {what}", path.display()));
    let mark = b"<AppendedData encoding=\"raw\">";
    let at = bytes.windows(mark.len()).position(|w| w == mark).ok_or_else(|| bad("no raw appended data"))?;
    let after = at + mark.len();
    let start = after
        + bytes[after..].iter().position(|&b| b == b'_').ok_or_else(|| bad("no '_' before the data"))?
        + 1;
    let head = String::from_utf8_lossy(&bytes[..at]);
    let attr = |tag: &str, key: &str| -> Option<String> {
        let k = tag.find(&format!(" {key}=\""))? + key.len() + 3;
        Some(tag[k..k + tag[k..].find('"')?].to_string())
    };
    let mut out = std::collections::BTreeMap::new();
    for tag in head.split("<DataArray").skip(1) {
        let tag = &tag[..tag.find('>').unwrap_or(tag.len())];
        if attr(tag, "type").as_deref() != Some(ty) {
            continue;
        }
        let (Some(name), Some(offset)) = (attr(tag, "Name"), attr(tag, "offset")) else { continue };
        let o = start + offset.parse::<usize>().map_err(|_| bad("an offset that is not a number"))?;
        let n = bytes.get(o..o + 8).ok_or_else(|| bad("data shorter than its offsets"))?;
        let n = u64::from_le_bytes(n.try_into().expect("8 bytes")) as usize;
        let data = bytes.get(o + 8..o + 8 + n).ok_or_else(|| bad("data shorter than its block"))?;
        let v = data.chunks_exact(size).map(&value).collect();
        out.insert(name, v);
    }
    Ok(out)
}

#[cfg(test)]
mod read_tests {
    use super::*;

    #[test]
    fn float_arrays_read_back_from_a_capsule_file() {
        let dir = std::env::temp_dir().join(format!("tilth-vtk-read-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("c.vtu");
        let centres = [[0.1, 0.2, 0.3], [1.0, -2.0, 3.5]];
        let axes = [[1.0, 0.0, 0.0], [0.0, 0.6, 0.8]];
        let extra = [DataArray::ints("id", vec![4, 7]), DataArray::scalars("speed", vec![0.5, 2.5])];
        write_capsules_vtu(&path, &centres, &axes, &[0.21, 0.3], &[0.0018, 0.01], &extra).unwrap();
        let a = read_f64_arrays(&path).unwrap();
        assert_eq!(a["Points"], [0.1, 0.2, 0.3, 1.0, -2.0, 3.5]);
        assert_eq!(a["axis"], [1.0, 0.0, 0.0, 0.0, 0.6, 0.8]);
        assert_eq!(a["length"], [0.21, 0.3]);
        assert_eq!(a["radius"], [0.0018, 0.01]);
        assert_eq!(a["speed"], [0.5, 2.5]);
        assert!(!a.contains_key("id"), "Int32 arrays are skipped");
        let ints = read_i32_arrays(&path).unwrap();
        assert_eq!(ints["id"], [4, 7]);
        assert!(!ints.contains_key("speed"), "Float64 arrays are not Int32 ones");
        std::fs::write(&path, "<VTKFile/>").unwrap();
        assert!(read_f64_arrays(&path).unwrap_err().to_string().contains("no raw appended data"));
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[cfg(test)]
mod pvd_load_tests {
    use super::*;

    #[test]
    fn pvd_reads_back_what_it_wrote() {
        let dir = std::env::temp_dir().join(format!("tilth-pvd-load-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut p = Pvd::new(dir.join("a.pvd"));
        p.add(0.0, "vtk/s_0.vtu", 0);
        p.add(1.5e-3, "vtk/w_&0.vtp", 1);
        p.write().unwrap();
        let q = Pvd::load(dir.join("a.pvd")).unwrap();
        assert_eq!(q.entries(), p.entries());
        assert!(Pvd::load(dir.join("missing.pvd")).unwrap().entries().is_empty());
    }
}
