//! The tracer log: a synthetic pass written and read back, displacements, plots, and the
//! resume after a crash.

use std::path::{Path, PathBuf};

use tilth_measure::{MeasureError, Tracer, TracerLog, TRACER_HEADER};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tilth-measure-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn tracers() -> Vec<Tracer> {
    vec![Tracer::new(300_001, "D0"), Tracer::new(300_002, "D60"), Tracer::new(300_007, "D360")]
}

const DT: f64 = 1e-3;
const SPEED: f64 = 2.222;

/// Sample `i` of a synthetic pass: tracer k is thrown forward, sideways and buried as the
/// tool goes by, by amounts that grow with k.
fn sample(i: usize) -> (f64, f64, Vec<[f64; 3]>) {
    let t = 0.1 + i as f64 * DT;
    let travel = SPEED * i as f64 * DT;
    let pos = (0..3)
        .map(|k| {
            let s = (travel / 0.1).min(1.0) * (1.0 + k as f64);
            [0.6 + 0.06 * k as f64 + 0.03 * s, 0.2 + 0.02 * s, 0.16 - 0.01 * s]
        })
        .collect();
    (t, travel, pos)
}

/// Parses `tracers.csv`: (id, name, time, travel, x, y, z) per row.
fn read(path: &Path) -> Vec<(u32, String, [f64; 5])> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(TRACER_HEADER));
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), 7, "{l}");
            let v: Vec<f64> = f[2..].iter().map(|x| x.parse().unwrap()).collect();
            (f[0].parse().unwrap(), f[1].to_string(), [v[0], v[1], v[2], v[3], v[4]])
        })
        .collect()
}

/// Numbers are written to read back exactly.
fn close(a: f64, b: f64) -> bool {
    a == b
}

#[test]
fn a_pass_is_written_in_long_format_and_reads_back() {
    let dir = scratch("tracers");
    let path = dir.join("tracers.csv");
    let mut log = TracerLog::create(&path, tracers(), DT).unwrap();
    for i in 0..80 {
        let (t, travel, pos) = sample(i);
        assert!(log.due(t), "sample {i} is due");
        log.record(t, travel, &pos).unwrap();
        assert!(!log.due(t + 0.5 * DT));
    }
    log.flush().unwrap();
    let rows = read(&path);
    assert_eq!(rows.len(), 80 * 3);
    for (n, (id, name, v)) in rows.iter().enumerate() {
        let (i, k) = (n / 3, n % 3);
        let (t, travel, pos) = sample(i);
        assert_eq!((*id, name.as_str()), (tracers()[k].id, tracers()[k].name.as_str()));
        assert!(close(v[0], t) && close(v[1], travel), "row {n}");
        for c in 0..3 {
            assert!(close(v[2 + c], pos[k][c]), "row {n}");
        }
    }
    // final displacements: last minus first sample, exactly as recorded
    let d = log.displacements();
    let (first, last) = (sample(0).2, sample(79).2);
    assert_eq!(d.len(), 3);
    for (k, dk) in d.iter().enumerate() {
        assert_eq!((dk.id, dk.name.as_str()), (tracers()[k].id, tracers()[k].name.as_str()));
        assert_eq!((dk.initial, dk.last), (first[k], last[k]));
        assert_eq!(
            (dk.dx, dk.dy, dk.dz),
            (last[k][0] - first[k][0], last[k][1] - first[k][1], last[k][2] - first[k][2])
        );
    }
    // the pass threw D360 three times as far as D0: 0.03, 0.02, −0.01 m per unit
    assert!((d[0].dx - 0.03).abs() < 1e-12 && (d[2].dx - 0.09).abs() < 1e-12);
    assert!((d[2].dz + 0.03).abs() < 1e-12);
    assert_eq!(log.samples(1).len(), 80);
    log.finish().unwrap();
}

fn png_size(path: &Path) -> (u32, u32) {
    let reader = png::Decoder::new(std::fs::File::open(path).unwrap()).read_info().unwrap();
    (reader.info().width, reader.info().height)
}

#[test]
fn displacement_plots_are_valid_pngs() {
    let dir = scratch("tracer-plots");
    let mut log = TracerLog::create(dir.join("tracers.csv"), tracers(), DT).unwrap();
    for i in 0..120 {
        let (t, travel, pos) = sample(i);
        log.record(t, travel, &pos).unwrap();
    }
    let files = log.plot(&dir).unwrap();
    let names: Vec<String> =
        files.iter().map(|f| f.file_name().unwrap().to_string_lossy().into_owned()).collect();
    assert_eq!(names, ["tracers_dx.png", "tracers_dy.png", "tracers_dz.png"]);
    for f in &files {
        assert_eq!(png_size(f), (1200, 700), "{}", f.display());
        assert!(std::fs::metadata(f).unwrap().len() > 10_000, "a drawn plot");
    }
}

#[test]
fn resume_drops_samples_after_the_checkpoint_and_a_torn_sample() {
    let dir = scratch("tracer-resume");
    let path = dir.join("tracers.csv");
    let mut log = TracerLog::create(&path, tracers(), DT).unwrap();
    for i in 0..50 {
        let (t, travel, pos) = sample(i);
        log.record(t, travel, &pos).unwrap();
    }
    log.finish().unwrap();
    // the run died while writing sample 50: one whole row and half of the next
    let mut text = std::fs::read_to_string(&path).unwrap();
    let (t50, _, _) = sample(50);
    text.push_str(&format!("300001,D0,{t50:.9e},1.0e-1,6.0e-1,2.0e-1,1.6e-1\n300002,D60,{t50:.9e},1.0"));
    std::fs::write(&path, &text).unwrap();

    // its checkpoint was at sample 39
    let (t39, _, _) = sample(39);
    let mut log = TracerLog::resume(&path, tracers(), DT, t39).unwrap();
    assert_eq!(log.samples(0).len(), 40);
    assert_eq!(log.samples(2).last().unwrap().position, sample(39).2[2]);
    assert!(!log.due(t39) && log.due(t39 + DT), "the next sample is an interval after the last kept");
    assert_eq!(read(&path).len(), 40 * 3, "the file is cut back to the kept samples");
    for i in 40..60 {
        let (t, travel, pos) = sample(i);
        assert!(log.sample(t, travel, || pos).unwrap());
    }
    log.finish().unwrap();
    let rows = read(&path);
    assert_eq!(rows.len(), 60 * 3);
    for (n, (_, _, v)) in rows.iter().enumerate() {
        assert!(close(v[0], sample(n / 3).0), "row {n} in time order");
    }
    // resuming at the very end keeps everything; a file of other tracers is refused
    let log = TracerLog::resume(&path, tracers(), DT, 1e9).unwrap();
    assert_eq!(log.samples(1).len(), 60);
    log.finish().unwrap();
    let other = vec![Tracer::new(300_001, "D0"), Tracer::new(300_002, "D120"), Tracer::new(300_007, "D360")];
    assert!(matches!(TracerLog::resume(&path, other, DT, 1e9), Err(MeasureError::Invalid(_))));
    assert!(matches!(
        TracerLog::resume(&path, tracers()[..2].to_vec(), DT, 1e9),
        Err(MeasureError::Invalid(_))
    ));
    std::fs::write(dir.join("x.csv"), "time_s,x\n").unwrap();
    assert!(matches!(
        TracerLog::resume(dir.join("x.csv"), tracers(), DT, 1e9),
        Err(MeasureError::Invalid(_))
    ));
    assert!(matches!(
        TracerLog::resume(dir.join("none.csv"), tracers(), DT, 1e9),
        Err(MeasureError::Io { .. })
    ));
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 2, "no temporary left behind: {names:?}");
}

#[test]
fn bad_input_is_refused() {
    let dir = scratch("tracer-bad");
    let p = dir.join("t.csv");
    let bad_names = [vec![Tracer::new(1, "D,0")], vec![Tracer::new(1, "")], vec![Tracer::new(1, "a\"b")]];
    for t in bad_names {
        assert!(matches!(TracerLog::create(&p, t, DT), Err(MeasureError::BadName(_))));
    }
    let twice = vec![Tracer::new(1, "D0"), Tracer::new(2, "D0")];
    assert!(matches!(TracerLog::create(&p, twice, DT), Err(MeasureError::DuplicateName(_))));
    assert!(matches!(TracerLog::create(&p, vec![], DT), Err(MeasureError::Invalid(_))));
    assert!(matches!(TracerLog::create(&p, tracers(), 0.0), Err(MeasureError::Invalid(_))));
    let mut log = TracerLog::create(&p, tracers(), DT).unwrap();
    let err = log.record(0.0, 0.0, &[[0.0; 3]; 2]).unwrap_err();
    assert!(matches!(err, MeasureError::LengthMismatch { got: 2, expected: 3, .. }), "{err:?}");
    assert!(matches!(log.record(f64::NAN, 0.0, &[[0.0; 3]; 3]), Err(MeasureError::Invalid(_))));
    assert!(log.displacements().is_empty(), "no samples, no displacements");
}
