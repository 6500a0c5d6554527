//! `power::integrate` (Eq 29) against closed forms: exact for constant and
//! linear power, O(h^2) for smooth power under uneven sampling; gaps marked
//! in the log or longer than the threshold are left out and reported;
//! windows add up to the total; bad input names its line (the CLI is in
//! cli::integrate).

use crate::common::refused_setting;
use morphwatt::error::{Error, Location};
use morphwatt::power::{integrate, read_layer_times, windows, Options, PowerLog};
use std::f64::consts::PI;

fn opts() -> Options {
    Options::default()
}

/// Uneven but smooth sample times on [0, t_end]: t = T (s + 0.1 sin(2 pi s) / (2 pi)).
fn uneven(n: usize, t_end: f64) -> Vec<f64> {
    (0..=n)
        .map(|i| {
            let s = i as f64 / n as f64;
            t_end * (s + 0.1 * (2.0 * PI * s).sin() / (2.0 * PI))
        })
        .collect()
}

#[test]
fn constant_is_exact() {
    let s: Vec<(f64, f64)> = uneven(37, 12.5).into_iter().map(|t| (t, 187.5)).collect();
    let r = integrate(&s, &opts()).unwrap();
    assert!((r.energy_j - 187.5 * 12.5).abs() < 1e-9, "{}", r.energy_j);
    assert_eq!(r.samples, 38);
    assert!(r.gaps.is_empty());
    assert!((r.duration_s - 12.5).abs() < 1e-12);
    assert!((r.covered_s - 12.5).abs() < 1e-12);
    assert!((r.mean_power_w() - 187.5).abs() < 1e-9);
}

#[test]
fn linear_ramp_is_exact() {
    // P = 50 + 3 t on [0, 20]: E = 50 * 20 + 1.5 * 400 = 1600 J.
    let s: Vec<(f64, f64)> = uneven(23, 20.0)
        .into_iter()
        .map(|t| (t, 50.0 + 3.0 * t))
        .collect();
    let r = integrate(&s, &opts()).unwrap();
    assert!((r.energy_j - 1600.0).abs() < 1e-9, "{}", r.energy_j);
    assert!((r.energy_kwh() - 1600.0 / 3.6e6).abs() < 1e-15);
}

#[test]
fn sine_converges_at_second_order() {
    // P = a + b sin(w t) on [0, T]: E = a T + b (1 - cos(w T)) / w.
    let (a, b, w, t_end) = (150.0_f64, 40.0_f64, 0.7_f64, 30.0_f64);
    let exact = a * t_end + b * (1.0 - (w * t_end).cos()) / w;
    let err = |n: usize| {
        let s: Vec<(f64, f64)> = uneven(n, t_end)
            .into_iter()
            .map(|t| (t, a + b * (w * t).sin()))
            .collect();
        (integrate(&s, &opts()).unwrap().energy_j - exact).abs()
    };
    let (e1, e2, e3) = (err(100), err(200), err(400));
    eprintln!("trapezoid errors at n = 100, 200, 400: {e1:e} {e2:e} {e3:e}");
    assert!(e1 > 1e-6, "the error must be measurable: {e1}");
    for (coarse, fine) in [(e1, e2), (e2, e3)] {
        let ratio = coarse / fine;
        assert!(
            (3.6..=4.4).contains(&ratio),
            "halving h should quarter the error: {coarse:e} -> {fine:e} (ratio {ratio})"
        );
    }
    // The leading term: about 0.4 J at n = 100, so 0.025 J at n = 400.
    assert!(e3 < 0.03, "{e3}");
}

#[test]
fn marked_gap_and_long_interval_are_excluded() {
    // 1 Hz samples of 100 W; a gap event between t = 4 and t = 7; an unmarked
    // 30 s hole between t = 10 and t = 40 (over 10 x the 1 s median).
    let mut text = String::from("time_s,power_w,event\n");
    for t in 0..=4 {
        text.push_str(&format!("{t},100,\n"));
    }
    text.push_str("4.5,,gap\n6.5,,reconnected\n");
    for t in 7..=10 {
        text.push_str(&format!("{t},100,\n"));
    }
    for t in 40..=42 {
        text.push_str(&format!("{t},100,\n"));
    }
    let log = PowerLog::parse(&text, "log.csv").unwrap();
    let r = log.integrate(&opts(), "log.csv").unwrap();
    // Integrated: [0,4] + [7,10] + [40,42] = 9 s at 100 W.
    assert_eq!(r.covered_s, 9.0);
    assert!((r.energy_j - 900.0).abs() < 1e-9, "{}", r.energy_j);
    assert_eq!(r.duration_s, 42.0);
    assert_eq!(r.max_gap_s, 10.0);
    assert_eq!(r.gaps.len(), 2);
    assert_eq!(
        (r.gaps[0].start_s, r.gaps[0].end_s, r.gaps[0].marked),
        (4.0, 7.0, true)
    );
    assert_eq!(
        (r.gaps[1].start_s, r.gaps[1].end_s, r.gaps[1].marked),
        (10.0, 40.0, false)
    );

    // A larger threshold keeps the hole; bridging integrates both.
    let with = |max_gap_s, bridge_gaps| {
        log.integrate(
            &Options {
                max_gap_s,
                bridge_gaps,
            },
            "log.csv",
        )
        .unwrap()
    };
    let r = with(Some(60.0), false);
    assert_eq!(r.gaps.len(), 1);
    assert!((r.energy_j - 3900.0).abs() < 1e-9);
    // No threshold at all: only the marked gap.
    let r = with(Some(f64::INFINITY), false);
    assert_eq!(r.gaps.len(), 1);
    assert!((r.energy_j - 3900.0).abs() < 1e-9);
    let r = with(None, true);
    assert_eq!(r.gaps.len(), 2);
    assert!((r.energy_j - 4200.0).abs() < 1e-9);
    assert_eq!(r.covered_s, 42.0);
}

#[test]
fn a_stop_event_also_marks_a_gap() {
    let log = PowerLog::parse("0,10\n1,10\n1,,stop\n2,10\n3,10\n", "x").unwrap();
    let r = log.integrate(&opts(), "x").unwrap();
    assert_eq!(r.gaps.len(), 1);
    assert_eq!(r.energy_j, 20.0);
}

#[test]
fn windows_sum_to_the_total_and_interpolate() {
    // Ramp P = 10 + 2 t: window [a, b] holds 10 (b - a) + (b^2 - a^2).
    let s: Vec<(f64, f64)> = uneven(17, 10.0)
        .into_iter()
        .map(|t| (t, 10.0 + 2.0 * t))
        .collect();
    let ramp = |a: f64, b: f64| 10.0 * (b - a) + (b * b - a * a);
    let bounds = [0.0, 1.3, 1.3, 4.77, 9.0, 10.0];
    let w = windows(&s, &bounds, &opts()).unwrap();
    assert_eq!(w.len(), 5);
    for k in 0..5 {
        let want = ramp(bounds[k], bounds[k + 1]);
        assert!((w[k] - want).abs() < 1e-9, "window {k}: {} vs {want}", w[k]);
    }
    let total = integrate(&s, &opts()).unwrap().energy_j;
    assert!((w.iter().sum::<f64>() - total).abs() < 1e-9);
    // Outside the samples: nothing.
    let w = windows(&s, &[-5.0, 0.0, 10.0, 20.0], &opts()).unwrap();
    assert_eq!(w[0], 0.0);
    assert_eq!(w[2], 0.0);
    assert!((w[1] - total).abs() < 1e-9);

    // With gaps, the windows leave them out too and still add up.
    let log = PowerLog::parse("0,5\n1,5\n2,5\n2.5,,gap\n3,5\n4,5\n50,5\n51,5\n", "g").unwrap();
    let r = log.integrate(&opts(), "g").unwrap();
    assert_eq!(r.energy_j, 20.0);
    let w = log.windows(&[0.0, 1.5, 3.5, 51.0], &opts(), "g").unwrap();
    assert_eq!(w, vec![7.5, 5.0, 7.5]);
}

#[test]
fn layers_from_a_file() {
    let log = PowerLog::parse("t,w\n0,100\n10,100\n20,100\n", "l").unwrap();
    let starts = read_layer_times("layer,time_s\n0,0\n1,5\n2,12\n", "layers.csv").unwrap();
    let l = log.layers(&starts, &opts(), "l").unwrap();
    let e: Vec<f64> = l.iter().map(|x| x.energy_j).collect();
    assert_eq!(e, vec![500.0, 700.0, 800.0]);
    assert_eq!(l[2].end_s, 20.0);
    assert_eq!(l[1].index, 1);
}

fn parse_err(text: &str) -> (Location, String) {
    let log = PowerLog::parse(text, "bad.csv");
    let e = match log {
        Err(e) => e,
        Ok(l) => l.integrate(&opts(), "bad.csv").unwrap_err(),
    };
    match &e {
        Error::Parse { location, .. } => (*location, e.to_string()),
        other => panic!("expected a parse error, got {other}"),
    }
}

#[test]
fn bad_input_names_the_line() {
    let (loc, msg) = parse_err("time_s,power_w,event\n0,1,\n1,nan,\n");
    assert_eq!(loc, Location::Line(3), "{msg}");
    assert!(msg.contains("bad.csv") && msg.contains("not"), "{msg}");
    let (loc, msg) = parse_err("0,1\n2,1\n# c\n1,1\n");
    assert_eq!(loc, Location::Line(4), "{msg}");
    assert!(msg.contains("earlier"), "{msg}");
    let (loc, msg) = parse_err("time_s,power_w,event\n0,1,\n");
    assert_eq!(loc, Location::Whole, "{msg}");
    assert!(msg.contains("at least 2"), "{msg}");
    let (loc, msg) = parse_err("0,1\n1;2\n");
    assert_eq!(loc, Location::Line(2), "{msg}");
    let (loc, msg) = parse_err("0,1\n1,2,\n2,,unplugged\n");
    assert_eq!(loc, Location::Line(3), "{msg}");
    assert!(msg.contains("unknown event"), "{msg}");
    let (loc, _) = parse_err("0,1\n1,,\n");
    assert_eq!(loc, Location::Line(2));
    let (loc, _) = parse_err("0,1\n1,2,gap\n");
    assert_eq!(loc, Location::Line(2));

    // In memory: InvalidArgument naming the sample.
    let e = integrate(&[(0.0, 1.0), (1.0, f64::NAN)], &opts()).unwrap_err();
    assert!(
        matches!(e, Error::InvalidArgument(ref m) if m.contains("sample 1")),
        "{e}"
    );
    let e = integrate(&[(0.0, 1.0), (-1.0, 1.0)], &opts()).unwrap_err();
    assert!(e.to_string().contains("earlier"), "{e}");
    assert!(integrate(&[(0.0, 1.0)], &opts()).is_err());
    assert!(integrate(&[], &opts()).is_err());
    assert!(integrate(
        &[(0.0, 1.0), (1.0, 1.0)],
        &Options {
            max_gap_s: Some(-1.0),
            bridge_gaps: false
        }
    )
    .is_err());
    assert!(windows(&[(0.0, 1.0), (1.0, 1.0)], &[1.0, 0.0], &opts()).is_err());
    assert!(read_layer_times("0\nx\n", "l").is_err());
}

/// A row torn by a crash mid-write (the meter's format has three fields per
/// row) is skipped, and nothing is integrated across it.
#[test]
fn torn_rows_of_the_meter_log_are_skipped_and_split_the_log() {
    use morphwatt::power::{Options, PowerLog};
    let text = "time_s,power_w,event\n0,10,\n1,10,\n2.000,3\n3,10,\n4,10,\n17659\n5,10,\n";
    let log = PowerLog::parse(text, "log.csv").unwrap();
    assert_eq!(log.torn, vec![4, 7]);
    assert_eq!(log.samples.len(), 5);
    let r = log.integrate(&Options::default(), "log.csv").unwrap();
    // Only 0-1 and 3-4 are whole intervals of 10 W.
    assert_eq!(r.energy_j, 20.0);
    assert_eq!(r.gaps.len(), 2);
}

#[test]
fn integrate_options_refuse_a_bad_gap_threshold_first() {
    Options::default().validate().unwrap();
    for ok in [1e-9, 60.0, f64::INFINITY] {
        Options {
            max_gap_s: Some(ok),
            bridge_gaps: false,
        }
        .validate()
        .unwrap();
    }
    let log = PowerLog::parse("0,1\n1,1\n2,1\n", "p.csv").unwrap();
    for bad in [0.0, -1.0, f64::NAN, f64::NEG_INFINITY] {
        let o = Options {
            max_gap_s: Some(bad),
            bridge_gaps: true,
        };
        assert_eq!(refused_setting(o.validate()), "max_gap_s", "{bad}");
        // Before the samples are looked at: one sample is too few, but the
        // options are the error.
        assert_eq!(refused_setting(integrate(&[(0.0, 1.0)], &o)), "max_gap_s");
        assert_eq!(refused_setting(windows(&[], &[0.0, 1.0], &o)), "max_gap_s");
        assert_eq!(refused_setting(log.integrate(&o, "p.csv")), "max_gap_s");
        assert_eq!(
            refused_setting(log.layers(&[(0, 0.0)], &o, "p.csv")),
            "max_gap_s"
        );
    }
}

#[test]
fn meter_options_refuse_bad_values_before_the_port_is_opened() {
    use morphwatt::power::{Logger, MeterOptions, Protocol};
    use std::sync::atomic::AtomicBool;
    use std::sync::Arc;
    use std::time::Duration;
    for p in [
        Protocol::Csv,
        Protocol::Pzem { address: 0xF8 },
        Protocol::Pzem { address: 0x01 },
        Protocol::Scpi {
            query: ":MEAS:POW?".into(),
        },
    ] {
        MeterOptions::new("/dev/ttyUSB0", p).validate().unwrap();
    }
    type Edit = fn(&mut MeterOptions);
    let bad: [(Edit, &str); 6] = [
        (|o| o.protocol = Protocol::Pzem { address: 0 }, "protocol"),
        (
            |o| o.protocol = Protocol::Pzem { address: 0xF9 },
            "protocol",
        ),
        (|o| o.baud = 0, "baud"),
        (|o| o.timeout = Duration::ZERO, "timeout"),
        (|o| o.backoff_min = Duration::ZERO, "backoff_min"),
        (
            |o| o.backoff_max = Duration::from_millis(100),
            "backoff_max",
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("p.csv");
    for (edit, field) in bad {
        // A port that does not exist: the settings are refused first.
        let mut o = MeterOptions::new("/nonexistent/ttyUSB9", Protocol::Csv);
        edit(&mut o);
        assert_eq!(refused_setting(o.validate()), field);
        let stop = Arc::new(AtomicBool::new(false));
        assert_eq!(refused_setting(Logger::open(o, &log, stop)), field);
        assert!(!log.exists(), "{field}: the log was created");
    }
}

#[test]
fn a_power_log_that_is_no_regular_file_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let zero = dir.path().join("zero.csv");
    std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
    for p in [dir.path().to_path_buf(), zero] {
        match PowerLog::load(&p) {
            Err(Error::Io { path, source }) => {
                assert_eq!(path, p);
                let msg = source.to_string();
                assert!(msg.contains("power log"), "{msg}");
                assert!(
                    msg.contains("directory") || msg.contains("not a regular file"),
                    "{msg}"
                );
            }
            other => panic!("{}: {other:?}", p.display()),
        }
    }
    // A regular file still loads.
    let ok = dir.path().join("ok.csv");
    std::fs::write(&ok, "time_s,power_w,event\n0,2,\n1,2,\n").unwrap();
    let r = PowerLog::load(&ok)
        .unwrap()
        .integrate(&opts(), "ok.csv")
        .unwrap();
    assert_eq!(r.energy_j, 2.0);
}
