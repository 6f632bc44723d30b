//! Sphere packings from other codes: centres (and radii) read from plain `x y z [r]` text or
//! from a LAMMPS data file, so a settled state made elsewhere (the `granular` benchmark's
//! `settled.xyz`, a LAMMPS or LIGGGHTS packing) can be loaded as it is.
//!
//! Plain text: one sphere a line, three or four numbers separated by blanks or commas; blank
//! lines and lines starting with `#` are skipped. LAMMPS data files (recognised by an
//! `Atoms` section) are read for `atom_style sphere` (`id type diameter density x y z`) and
//! `atom_style atomic` (`id type x y z`); the style comes from the section's `# style`
//! comment, else from the column count (7 → sphere, 5 → atomic). Atoms are returned in
//! ascending id order, whatever their order in the file.

use crate::error::GeometryError;
use glam::DVec3;

/// One sphere of a packing; `radius` is `None` where the file gives centres only.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointSphere {
    pub centre: DVec3,
    pub radius: Option<f64>,
}

/// What went wrong where, for [`GeometryError::Points`].
fn bad(source_name: &str, line: usize, message: impl Into<String>) -> GeometryError {
    GeometryError::Points { source_name: source_name.to_string(), line, message: message.into() }
}

/// Reads a packing file (plain text or LAMMPS data, told apart by the content).
pub fn load_points(path: &std::path::Path) -> Result<Vec<PointSphere>, GeometryError> {
    let source_name = path.display().to_string();
    let bytes = std::fs::read(path)
        .map_err(|error| GeometryError::Read { source_name: source_name.clone(), error })?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let line = 1 + e.as_bytes()[..e.utf8_error().valid_up_to()].iter().filter(|&&b| b == b'\n').count();
        bad(&source_name, line, "the file is not UTF-8 text (a binary file?)")
    })?;
    parse_points(&text, &source_name)
}

/// Parses a packing from text; `source_name` is used in messages.
pub fn parse_points(text: &str, source_name: &str) -> Result<Vec<PointSphere>, GeometryError> {
    let spheres = if text.lines().any(|l| strip_comment(l).trim() == "Atoms") {
        parse_lammps(text, source_name)?
    } else {
        parse_plain(text, source_name)?
    };
    if spheres.is_empty() {
        return Err(bad(source_name, 0, "no spheres in the file"));
    }
    Ok(spheres)
}

fn strip_comment(line: &str) -> &str {
    line.split('#').next().unwrap_or("")
}

/// The numbers of one line, with the line number in the error.
fn numbers(fields: &[&str], source_name: &str, line: usize) -> Result<Vec<f64>, GeometryError> {
    fields
        .iter()
        .map(|f| match f.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            Ok(_) => Err(bad(source_name, line, format!("'{f}' is not a finite number"))),
            Err(_) => Err(bad(source_name, line, format!("'{f}' is not a number"))),
        })
        .collect()
}

fn checked_radius(r: f64, source_name: &str, line: usize) -> Result<f64, GeometryError> {
    if r > 0.0 {
        Ok(r)
    } else {
        Err(bad(source_name, line, format!("radius {r} must be positive")))
    }
}

fn parse_plain(text: &str, source_name: &str) -> Result<Vec<PointSphere>, GeometryError> {
    let mut out = Vec::new();
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        if raw.trim_start().starts_with('#') || raw.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> =
            raw.split(|c: char| c.is_whitespace() || c == ',').filter(|f| !f.is_empty()).collect();
        if !(3..=4).contains(&fields.len()) {
            return Err(bad(
                source_name,
                line,
                format!("expected 'x y z' or 'x y z r' (3 or 4 numbers), found {} fields", fields.len()),
            ));
        }
        let v = numbers(&fields, source_name, line)?;
        let radius = match v.get(3) {
            Some(&r) => Some(checked_radius(r, source_name, line)?),
            None => None,
        };
        out.push(PointSphere { centre: DVec3::new(v[0], v[1], v[2]), radius });
    }
    Ok(out)
}

/// LAMMPS atom styles this reader understands.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Style {
    Sphere,
    Atomic,
}

fn parse_lammps(text: &str, source_name: &str) -> Result<Vec<PointSphere>, GeometryError> {
    let lines: Vec<&str> = text.lines().collect();
    let mut declared = None;
    for (k, l) in lines.iter().enumerate() {
        let f: Vec<&str> = strip_comment(l).split_whitespace().collect();
        if f.len() == 2 && f[1] == "atoms" {
            declared = Some(f[0].parse::<usize>().map_err(|_| bad(source_name, k + 1, "bad atom count"))?);
        }
    }
    let start = lines.iter().position(|l| strip_comment(l).trim() == "Atoms").expect("checked by the caller");
    let mut style = match lines[start].split_once('#').map(|(_, s)| s.trim()) {
        Some("sphere") => Some(Style::Sphere),
        Some("atomic") => Some(Style::Atomic),
        Some(other) if !other.is_empty() => {
            return Err(bad(
                source_name,
                start + 1,
                format!("atom style '{other}' is not supported; use 'sphere' or 'atomic'"),
            ))
        }
        _ => None,
    };
    let mut atoms: Vec<(i64, PointSphere)> = Vec::new();
    let mut seen_data = false;
    for (k, raw) in lines.iter().enumerate().skip(start + 1) {
        let line = k + 1;
        let body = strip_comment(raw).trim();
        if body.is_empty() {
            if seen_data {
                break; // the blank line after the section
            }
            continue;
        }
        if body.chars().next().is_some_and(|c| c.is_ascii_alphabetic()) {
            break; // the next section header (Velocities, Masses, ...)
        }
        seen_data = true;
        let fields: Vec<&str> = body.split_whitespace().collect();
        let st = *style.get_or_insert(match fields.len() {
            7 | 10 => Style::Sphere,
            5 | 8 => Style::Atomic,
            n => {
                return Err(bad(
                    source_name,
                    line,
                    format!(
                    "cannot tell the atom style from {n} columns; add '# sphere' or '# atomic' after 'Atoms'"
                ),
                ))
            }
        });
        let (need, xyz, diameter) = match st {
            Style::Sphere => (7, 4, Some(2)),
            Style::Atomic => (5, 2, None),
        };
        if fields.len() != need && fields.len() != need + 3 {
            return Err(bad(
                source_name,
                line,
                format!("expected {need} columns (or {} with image flags), found {}", need + 3, fields.len()),
            ));
        }
        let id: i64 = fields[0]
            .parse()
            .map_err(|_| bad(source_name, line, format!("atom id '{}' is not an integer", fields[0])))?;
        let v = numbers(&fields[1..need], source_name, line)?;
        let radius = match diameter {
            Some(d) => Some(checked_radius(0.5 * v[d - 1], source_name, line)?),
            None => None,
        };
        atoms.push((id, PointSphere { centre: DVec3::new(v[xyz - 1], v[xyz], v[xyz + 1]), radius }));
    }
    if let Some(n) = declared {
        if n != atoms.len() {
            return Err(bad(
                source_name,
                start + 1,
                format!("the header declares {n} atoms but the Atoms section has {}", atoms.len()),
            ));
        }
    }
    atoms.sort_by_key(|a| a.0);
    if let Some(w) = atoms.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(bad(source_name, start + 1, format!("atom id {} appears twice", w[0].0)));
    }
    Ok(atoms.into_iter().map(|a| a.1).collect())
}
