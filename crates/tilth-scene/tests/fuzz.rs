//! Fuzzing the scenario reader: shipped scenarios, randomly broken (lines dropped,
//! doubled or cut, values swapped for hostile ones, stray bytes), must each load or be
//! refused with an error value that names the file — never a panic. The unit parser gets
//! the same treatment on its own.
//!
//! Cases per property: 400 by default (seconds, for CI); `TILTH_FUZZ_CASES=200000` for a
//! long run by hand (see docs/testing.md).

use proptest::prelude::*;
use tilth_scene::units::{parse_quantity, Density, Length, Speed, Stiffness};

fn config(default: u32) -> ProptestConfig {
    let cases = std::env::var("TILTH_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(default);
    ProptestConfig { cases, failure_persistence: None, ..ProptestConfig::default() }
}

const SCENARIOS: [&str; 4] = [
    include_str!("../../../scenarios/quickstart.toml"),
    include_str!("../../../scenarios/blade_block.toml"),
    include_str!("../../../scenarios/ch3/scaled_L125.toml"),
    include_str!("../../../studies/tiny/drop.toml"),
];

/// Values a careless or hostile user might write in place of any value.
const HOSTILE: [&str; 24] = [
    "-1",
    "0",
    "1e400",
    "\"1e400 mm\"",
    "\"nan mm\"",
    "nan",
    "inf",
    "\"\"",
    "[]",
    "{}",
    "\"10 parsecs\"",
    "true",
    "\"-5 mm\"",
    "1e30",
    "99999999999999999999",
    "\"0 N/m\"",
    "[\"1 m\"]",
    "[1, 2]",
    "\"1e-300 s\"",
    "{ a = 1 }",
    "\"../../x\"",
    "\"\\u0000\"",
    "-0.0",
    "4294967297",
];

#[derive(Clone, Debug)]
enum Edit {
    DropLine(usize),
    DoubleLine(usize),
    CutAt(usize),
    Value(usize, usize),
    Insert(usize, char),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        any::<usize>().prop_map(Edit::DropLine),
        any::<usize>().prop_map(Edit::DoubleLine),
        any::<usize>().prop_map(Edit::CutAt),
        (any::<usize>(), 0..HOSTILE.len()).prop_map(|(l, v)| Edit::Value(l, v)),
        (any::<usize>(), prop_oneof![Just('\0'), Just('['), Just('"'), Just('='), Just('\n'), any::<char>()])
            .prop_map(|(at, c)| Edit::Insert(at, c)),
    ]
}

fn apply(text: &str, edits: &[Edit]) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for e in edits {
        if lines.is_empty() {
            break;
        }
        let n = lines.len();
        match *e {
            Edit::DropLine(i) => {
                lines.remove(i % n);
            }
            Edit::DoubleLine(i) => {
                let l = lines[i % n].clone();
                lines.insert(i % n, l);
            }
            Edit::CutAt(i) => lines.truncate(i % n + 1),
            Edit::Value(i, v) => {
                // the value lines (key = value) of the file, one picked
                let values: Vec<usize> = (0..n).filter(|&k| lines[k].contains(" = ")).collect();
                if let Some(&k) = values.get(i % values.len().max(1)) {
                    let key = lines[k].split(" = ").next().unwrap().to_string();
                    lines[k] = format!("{key} = {}", HOSTILE[v]);
                }
            }
            Edit::Insert(i, c) => {
                let l = &mut lines[i % n];
                let at = l.char_indices().map(|(k, _)| k).nth(i % (l.chars().count() + 1)).unwrap_or(l.len());
                l.insert(at, c);
            }
        }
    }
    lines.join("\n")
}

proptest! {
    #![proptest_config(config(400))]

    #[test]
    fn a_broken_scenario_loads_or_is_refused_naming_the_file(
        which in 0..SCENARIOS.len(),
        edits in proptest::collection::vec(edit(), 1..5),
    ) {
        let text = apply(SCENARIOS[which], &edits);
        if let Err(e) = tilth_scene::parse(&text, "fuzz.toml") {
            let m = e.to_string();
            prop_assert!(m.contains("fuzz.toml"), "an error that does not name the file: {m}");
        }
    }

    #[test]
    fn any_quantity_text_is_a_finite_value_or_an_error(text in any::<String>(), n in any::<f64>(), u in 0..6usize) {
        let units = ["mm", "m", "km/h", "N/m", "kg/m3", "parsec"];
        let glued = format!("{n} {}", units[u]);
        for t in [text.as_str(), glued.as_str()] {
            for v in [
                parse_quantity::<Length>(t),
                parse_quantity::<Speed>(t),
                parse_quantity::<Stiffness>(t),
                parse_quantity::<Density>(t),
            ] {
                match v {
                    Ok(x) => prop_assert!(x.is_finite(), "{t:?} → {x}"),
                    Err(m) => prop_assert!(!m.is_empty()),
                }
            }
        }
    }
}
