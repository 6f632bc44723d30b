//! The CSV writer: header, full-precision rows, errors.

use tilth_measure::{CsvWriter, MeasureError};

#[test]
fn header_and_rows() {
    let dir = std::env::temp_dir().join(format!("tilth-measure-{}-csv", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("forces.csv");
    let mut w = CsvWriter::create(&path, &["time_s", "draft_N", "note, with comma"]).unwrap();
    w.row(&[0.0, 1.0 / 3.0, -2.5e-7]).unwrap();
    w.row(&[1e-5, f64::NAN, f64::INFINITY]).unwrap();
    let err = w.row(&[1.0]).unwrap_err();
    assert!(matches!(err, MeasureError::RowLength { row: 3, got: 1, expected: 3, .. }), "{err:?}");
    assert!(
        err.to_string().ends_with("forces.csv: row 3 has 1 values but the header has 3 columns"),
        "{err}"
    );
    assert_eq!(w.rows(), 2);
    w.finish().unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(
        text,
        "time_s,draft_N,\"note, with comma\"\n\
         0.000000000e0,3.333333333e-1,-2.500000000e-7\n\
         1.000000000e-5,NaN,inf\n"
    );
    let back: Vec<f64> = text.lines().nth(1).unwrap().split(',').map(|v| v.parse().unwrap()).collect();
    assert!((back[1] - 1.0 / 3.0).abs() < 1e-9);
}
