//! Key paths, the one syntax of study factor keys (into the scenario) and output paths
//! (into a case's `summary.json`): `simulation.duration`, `tool[0].tilt_angle`,
//! `contact[1].kn`, and selectors `contact[materials=residue,soil].kn` (an array element
//! whose key equals the value; lists compare order-insensitively), `tool[name=disc].depth`,
//! `tools[name=disc].draft_n.mean`, `final_walls[name=bin.zmin].force_n[2]`. Values are set
//! in a `toml_edit` document, so the scenario's comments and layout survive in every case;
//! outputs are read by [`crate::results::extract`].

use toml_edit::{DocumentMut, Item, TableLike, Value};

/// One step of a path.
#[derive(Clone, Debug, PartialEq)]
pub enum Seg {
    Key(String),
    Index(usize),
    /// `[key=v1,v2]`
    Select {
        key: String,
        values: Vec<String>,
    },
}

/// A parsed key path.
#[derive(Clone, Debug, PartialEq)]
pub struct KeyPath {
    pub text: String,
    pub segs: Vec<Seg>,
}

impl std::fmt::Display for KeyPath {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str(&self.text)
    }
}

/// A key path that does not parse, or does not lead to a value: the message names the
/// path, where it stopped and what is there. (Derefs to the message.)
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct PathError(pub String);

impl std::ops::Deref for PathError {
    type Target = str;
    fn deref(&self) -> &str {
        &self.0
    }
}

impl From<String> for PathError {
    fn from(s: String) -> Self {
        PathError(s)
    }
}

fn valid_key(k: &str) -> bool {
    !k.is_empty() && k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

impl KeyPath {
    pub fn parse(text: &str) -> Result<KeyPath, PathError> {
        let bad = |why: &str| {
            PathError(format!(
                "key path \"{text}\": {why} (write e.g. \"simulation.duration\", \"contact[1].kn\", \
                 \"contact[materials=residue,soil].kn\")"
            ))
        };
        let mut segs = Vec::new();
        let chars: Vec<char> = text.trim().chars().collect();
        let mut i = 0;
        let mut expect_key = true;
        while i < chars.len() {
            match chars[i] {
                '.' => {
                    if expect_key {
                        return Err(bad("an empty key"));
                    }
                    expect_key = true;
                    i += 1;
                }
                '[' => {
                    if segs.is_empty() {
                        return Err(bad("a path starts with a key, not an index"));
                    }
                    let close =
                        chars[i..].iter().position(|&c| c == ']').ok_or_else(|| bad("a '[' without ']'"))?
                            + i;
                    let inner: String = chars[i + 1..close].iter().collect();
                    let inner = inner.trim();
                    if let Some((k, v)) = inner.split_once('=') {
                        let k = k.trim();
                        if !valid_key(k) {
                            return Err(bad(&format!("selector key \"{k}\" is not a key name")));
                        }
                        let values: Vec<String> =
                            v.split(',').map(|s| s.trim().trim_matches('"').to_string()).collect();
                        if values.iter().any(String::is_empty) {
                            return Err(bad("an empty selector value"));
                        }
                        segs.push(Seg::Select { key: k.to_string(), values });
                    } else {
                        let n: usize = inner
                            .parse()
                            .map_err(|_| bad(&format!("\"[{inner}]\" is neither an index nor key=value")))?;
                        segs.push(Seg::Index(n));
                    }
                    expect_key = false;
                    i = close + 1;
                }
                _ => {
                    if !expect_key {
                        return Err(bad("a key must follow a '.'"));
                    }
                    let end =
                        chars[i..].iter().position(|&c| c == '.' || c == '[').map_or(chars.len(), |p| p + i);
                    let k: String = chars[i..end].iter().collect();
                    if !valid_key(&k) {
                        return Err(bad(&format!("\"{k}\" is not a key name")));
                    }
                    segs.push(Seg::Key(k));
                    expect_key = false;
                    i = end;
                }
            }
        }
        if segs.is_empty() || expect_key {
            return Err(bad("it is empty or ends with '.'"));
        }
        Ok(KeyPath { text: text.trim().to_string(), segs })
    }
}

/// What is written at a path.
#[derive(Clone, Debug, PartialEq)]
pub enum NewValue {
    /// `"<number> <unit>"`
    Quantity(f64, String),
    /// A plain number; written as an integer when the scenario has an integer there.
    Number(f64),
    Integer(i64),
}

/// Shortest text that reads back as `v`; exponent form outside 1e-4..1e6.
pub fn fmt_number(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-4..1e6).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

enum Node<'a> {
    Table(&'a mut dyn TableLike),
    Array(&'a mut toml_edit::ArrayOfTables),
    Values(&'a mut toml_edit::Array),
    Scalar(String),
}

fn node_of_item(item: &mut Item) -> Node<'_> {
    match item {
        Item::ArrayOfTables(a) => Node::Array(a),
        Item::Value(Value::Array(a)) => Node::Values(a),
        Item::Value(Value::InlineTable(t)) => Node::Table(t),
        Item::Table(t) => Node::Table(t),
        Item::Value(v) => Node::Scalar(v.to_string().trim().to_string()),
        Item::None => Node::Scalar("nothing".into()),
    }
}

fn node_of_value(v: &mut Value) -> Node<'_> {
    match v {
        Value::Array(a) => Node::Values(a),
        Value::InlineTable(t) => Node::Table(t),
        v => Node::Scalar(v.to_string().trim().to_string()),
    }
}

/// A short name for an array element: its `name`, else its `materials`, else nothing.
fn label_of(t: &dyn TableLike) -> String {
    for k in ["name", "materials"] {
        if let Some(v) = t.get(k).and_then(Item::as_value) {
            return format!(" ({k} = {})", v.to_string().trim());
        }
    }
    String::new()
}

fn describe(node: &Node) -> String {
    match node {
        Node::Table(t) => {
            let keys: Vec<&str> = t.iter().map(|(k, _)| k).collect();
            if keys.is_empty() {
                "an empty table".into()
            } else {
                format!("a table with keys {}", keys.join(", "))
            }
        }
        Node::Array(a) => {
            let items: Vec<String> =
                a.iter().enumerate().map(|(i, t)| format!("[{i}]{}", label_of(t))).collect();
            format!("an array of {} tables: {}", a.len(), items.join(", "))
        }
        Node::Values(a) => format!("an array of {} values", a.len()),
        Node::Scalar(s) => format!("the value {s}, not a table or array"),
    }
}

fn strings_of(v: &Value) -> Option<Vec<String>> {
    match v {
        Value::String(s) => Some(vec![s.value().clone()]),
        Value::Array(a) => a.iter().map(|x| x.as_str().map(str::to_string)).collect(),
        _ => None,
    }
}

fn matches_selector(t: &dyn TableLike, key: &str, values: &[String]) -> bool {
    let Some(have) = t.get(key).and_then(Item::as_value).and_then(strings_of) else { return false };
    let mut a = have;
    let mut b = values.to_vec();
    a.sort();
    b.sort();
    a == b
}

fn step<'a>(node: Node<'a>, seg: &Seg, at: &str) -> Result<Node<'a>, String> {
    let no = |node: &Node, what: String| format!("{at} has no {what}: it is {}", describe(node));
    match (node, seg) {
        (Node::Table(t), Seg::Key(k)) => {
            if t.contains_key(k) {
                Ok(match t.get_mut(k).expect("checked") {
                    item => node_of_item(item),
                })
            } else {
                Err(no(&Node::Table(t), format!("key \"{k}\"")))
            }
        }
        (Node::Array(a), Seg::Index(i)) => {
            let n = a.len();
            if *i < n {
                Ok(Node::Table(a.get_mut(*i).expect("checked")))
            } else {
                Err(no(&Node::Array(a), format!("element [{i}] (indices start at 0)")))
            }
        }
        (Node::Values(a), Seg::Index(i)) => {
            if *i < a.len() {
                Ok(node_of_value(a.get_mut(*i).expect("checked")))
            } else {
                Err(no(&Node::Values(a), format!("element [{i}] (indices start at 0)")))
            }
        }
        (Node::Array(a), Seg::Select { key, values }) => {
            let hits: Vec<usize> = a
                .iter()
                .enumerate()
                .filter(|(_, t)| matches_selector(*t, key, values))
                .map(|(i, _)| i)
                .collect();
            match hits.as_slice() {
                [i] => Ok(Node::Table(a.get_mut(*i).expect("found"))),
                [] => Err(no(&Node::Array(a), format!("element with {key} = {}", values.join(",")))),
                many => Err(format!(
                    "{at}: {} elements have {key} = {} ({}); use an index",
                    many.len(),
                    values.join(","),
                    many.iter().map(|i| format!("[{i}]")).collect::<Vec<_>>().join(", ")
                )),
            }
        }
        (node, Seg::Key(k)) => Err(no(&node, format!("key \"{k}\""))),
        (node, Seg::Index(i)) => Err(no(&node, format!("element [{i}]"))),
        (node, Seg::Select { key, .. }) => Err(no(&node, format!("array to select by {key}"))),
    }
}

fn seg_text(s: &Seg) -> String {
    match s {
        Seg::Key(k) => format!(".{k}"),
        Seg::Index(i) => format!("[{i}]"),
        Seg::Select { key, values } => format!("[{key}={}]", values.join(",")),
    }
}

/// Whether the text of a scenario value carries a unit (`"20 deg"`), i.e. is a string that
/// starts with a number.
fn has_unit(v: &Value) -> bool {
    v.as_str().is_some_and(|s| {
        let first = s.trim().split_whitespace().next().unwrap_or("");
        first.parse::<f64>().is_ok() || first.chars().next().is_some_and(|c| c.is_ascii_digit() || c == '-')
    })
}

fn make_value(old: Option<&Value>, new: &NewValue, path: &KeyPath) -> Result<Value, String> {
    let v = match (new, old) {
        (NewValue::Quantity(x, unit), _) => Value::from(format!("{} {unit}", fmt_number(*x))),
        (NewValue::Integer(i), _) => Value::from(*i),
        (NewValue::Number(x), Some(Value::Integer(_))) => {
            if x.fract() != 0.0 || x.abs() > 9.0e15 {
                return Err(format!("{path} is a whole number in the scenario; level {x} is not"));
            }
            Value::from(*x as i64)
        }
        (NewValue::Number(_), Some(o)) if has_unit(o) => {
            return Err(format!(
                "{path} carries a unit in the scenario ({}); give the factor that unit (unit = \"…\")",
                o.to_string().trim()
            ))
        }
        (NewValue::Number(x), _) => Value::from(*x),
    };
    // keep the comment after the old value
    Ok(match old {
        Some(o) => {
            let mut v = v;
            *v.decor_mut() = o.decor().clone();
            v
        }
        None => v,
    })
}

/// Sets `path` in `doc` to `value`; the last key must exist unless `create`. Errors name the
/// path, the part that failed and what exists there.
pub fn set(doc: &mut DocumentMut, path: &KeyPath, value: &NewValue, create: bool) -> Result<(), PathError> {
    set_text(doc, path, value, create).map_err(PathError)
}

fn set_text(doc: &mut DocumentMut, path: &KeyPath, value: &NewValue, create: bool) -> Result<(), String> {
    let (last, parents) = path.segs.split_last().expect("paths are never empty");
    let mut node = Node::Table(doc.as_table_mut());
    let mut at = String::from("the scenario");
    for (k, seg) in parents.iter().enumerate() {
        node = step(node, seg, &at).map_err(|e| format!("{path}: {e}"))?;
        at = if k == 0 { seg_text(seg)[1..].to_string() } else { at.clone() + &seg_text(seg) };
    }
    let at_err = |e: String| format!("{path}: {e}");
    match (node, last) {
        (Node::Table(t), Seg::Key(k)) => {
            let old = t.get(k).and_then(Item::as_value).cloned();
            if t.get(k).is_some_and(|i| old.is_none() && !i.is_none()) {
                return Err(at_err(format!(
                    "{at}.{k} is a table or array of tables, not a value: it is {}",
                    describe(&node_of_item(t.get_mut(k).expect("present")))
                )));
            }
            if old.is_none() && !create {
                return Err(at_err(format!(
                    "{at} has no key \"{k}\": it is {} (add create = true to the set entry to add a key \
                     the scenario leaves at its default)",
                    describe(&Node::Table(t))
                )));
            }
            let v = make_value(old.as_ref(), value, path)?;
            t.insert(k, Item::Value(v));
            Ok(())
        }
        (Node::Values(a), Seg::Index(i)) => {
            let Some(old) = a.get(*i).cloned() else {
                return Err(at_err(format!(
                    "{at} has no element [{i}]: it is {}",
                    describe(&Node::Values(a))
                )));
            };
            let v = make_value(Some(&old), value, path)?;
            a.replace(*i, v);
            Ok(())
        }
        (node, seg) => Err(at_err(format!("{at} cannot hold {}: it is {}", &seg_text(seg), describe(&node)))),
    }
}

/// Reads the value at `path` as text (for listings), `None` when absent.
pub fn get_text(doc: &DocumentMut, path: &KeyPath) -> Option<String> {
    // reuse `set`'s walk on a copy: paths are short and documents small
    let mut copy = doc.clone();
    let (last, parents) = path.segs.split_last()?;
    let mut node = Node::Table(copy.as_table_mut());
    for seg in parents {
        node = step(node, seg, "").ok()?;
    }
    match (node, last) {
        (Node::Table(t), Seg::Key(k)) => {
            t.get(k).and_then(Item::as_value).map(|v| v.to_string().trim().to_string())
        }
        (Node::Values(a), Seg::Index(i)) => a.get(*i).map(|v| v.to_string().trim().to_string()),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DOC: &str = r#"
[simulation]
name = "x"
duration = "1 s" # how long

[[contact]]
materials = ["soil", "soil"]
kn = "1e5 N/m"
[[contact]]
materials = ["soil", "residue"]
kn = "970 N/m"
count = 3

[[tool]]
name = "disc"
start = ["-0.27 m", "0.3 m"]
"#;

    fn doc() -> DocumentMut {
        DOC.parse().unwrap()
    }

    #[test]
    fn paths_parse_and_reject_garbage() {
        let p = KeyPath::parse("contact[materials=residue, soil].kn").unwrap();
        assert_eq!(p.segs[0], Seg::Key("contact".into()));
        assert_eq!(
            p.segs[1],
            Seg::Select { key: "materials".into(), values: vec!["residue".into(), "soil".into()] }
        );
        assert_eq!(p.segs[2], Seg::Key("kn".into()));
        for bad in ["", "a..b", "[0].kn", "a[x].b", "a[0", "a.", "a b"] {
            assert!(KeyPath::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn set_by_index_selector_and_keep_comments() {
        let mut d = doc();
        set(&mut d, &KeyPath::parse("contact[0].kn").unwrap(), &NewValue::Quantity(5e4, "N/m".into()), false)
            .unwrap();
        set(
            &mut d,
            &KeyPath::parse("contact[materials=residue,soil].kn").unwrap(),
            &NewValue::Quantity(9.7, "N/m".into()),
            false,
        )
        .unwrap();
        set(
            &mut d,
            &KeyPath::parse("simulation.duration").unwrap(),
            &NewValue::Quantity(0.05, "s".into()),
            false,
        )
        .unwrap();
        set(&mut d, &KeyPath::parse("contact[1].count").unwrap(), &NewValue::Number(5.0), false).unwrap();
        set(
            &mut d,
            &KeyPath::parse("tool[name=disc].start[1]").unwrap(),
            &NewValue::Quantity(0.25, "m".into()),
            false,
        )
        .unwrap();
        let t = d.to_string();
        assert!(t.contains("kn = \"50000 N/m\""), "{t}");
        assert!(t.contains("kn = \"9.7 N/m\""), "{t}");
        assert!(t.contains("duration = \"0.05 s\" # how long"), "{t}");
        assert!(t.contains("count = 5\n"), "{t}");
        assert!(t.contains("start = [\"-0.27 m\", \"0.25 m\"]"), "{t}");
    }

    #[test]
    fn bad_paths_say_what_exists() {
        let mut d = doc();
        let q = NewValue::Quantity(1.0, "N/m".into());
        let e = set(&mut d, &KeyPath::parse("contact[2].kn").unwrap(), &q, false).unwrap_err();
        assert!(
            e.contains("no element [2]")
                && e.contains("an array of 2 tables")
                && e.contains("[1] (materials"),
            "{e}"
        );
        let e = set(&mut d, &KeyPath::parse("contact[0].kk").unwrap(), &q, false).unwrap_err();
        assert!(e.contains("contact[0] has no key \"kk\"") && e.contains("keys materials, kn"), "{e}");
        let e =
            set(&mut d, &KeyPath::parse("contact[materials=steel,soil].kn").unwrap(), &q, false).unwrap_err();
        assert!(e.contains("no element with materials = steel,soil"), "{e}");
        let e = set(&mut d, &KeyPath::parse("simulation.duration").unwrap(), &NewValue::Number(2.0), false)
            .unwrap_err();
        assert!(e.contains("carries a unit"), "{e}");
        let e = set(&mut d, &KeyPath::parse("contact[1].count").unwrap(), &NewValue::Number(2.5), false)
            .unwrap_err();
        assert!(e.contains("whole number"), "{e}");
        let e = set(&mut d, &KeyPath::parse("stage[0].name").unwrap(), &q, false).unwrap_err();
        assert!(e.contains("no key \"stage\""), "{e}");
        set(&mut d, &KeyPath::parse("simulation.seed").unwrap(), &NewValue::Integer(3), true).unwrap();
        assert_eq!(get_text(&d, &KeyPath::parse("simulation.seed").unwrap()).as_deref(), Some("3"));
    }
}
