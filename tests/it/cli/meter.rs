//! `morphwatt meter` against simulated meters on socat pseudo-terminal pairs:
//! PZEM-004T Modbus-RTU (with a bad CRC and an error reply), SCPI (with a
//! garbage line), a pushed CSV stream with a mid-run disconnect (socat
//! killed and restarted), Ctrl-C, and missing and busy ports.
//!
//! Needs `socat` (Debian package `socat`; `tests/run` installs it). Without
//! it these tests fail, unless MORPHWATT_SKIP_SERIAL=1.

use crate::common::{bin, Run};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Whether socat is here; panics naming the package unless skipping is asked for.
fn have_socat() -> bool {
    let ok = Command::new("socat")
        .arg("-V")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if ok {
        return true;
    }
    if std::env::var("MORPHWATT_SKIP_SERIAL").as_deref() == Ok("1") {
        eprintln!("socat not found; serial tests skipped (MORPHWATT_SKIP_SERIAL=1)");
        return false;
    }
    panic!(
        "socat not found: install the Debian package `socat` \
         (apt-get install --no-install-recommends socat), or set MORPHWATT_SKIP_SERIAL=1"
    );
}

/// Poll `cond` every 20 ms until it holds or `limit` passes.
fn wait_for(limit: Duration, mut cond: impl FnMut() -> bool) -> bool {
    let end = Instant::now() + limit;
    while Instant::now() < end {
        if cond() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    cond()
}

/// A socat pty pair: links `A` (the meter's end) and `B` (the simulator's).
struct Pair {
    child: Option<Child>,
    a: PathBuf,
    b: PathBuf,
}

impl Pair {
    fn start(dir: &Path) -> Pair {
        let a = dir.join("A");
        let b = dir.join("B");
        let _ = std::fs::remove_file(&a);
        let _ = std::fs::remove_file(&b);
        let child = Command::new("socat")
            .arg("-d")
            .arg("-d")
            .arg(format!("pty,raw,echo=0,link={}", a.display()))
            .arg(format!("pty,raw,echo=0,link={}", b.display()))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("spawn socat");
        assert!(
            wait_for(Duration::from_secs(10), || a.exists() && b.exists()),
            "socat did not create {} and {}",
            a.display(),
            b.display()
        );
        Pair {
            child: Some(child),
            a,
            b,
        }
    }

    /// Terminate socat (SIGTERM: it removes its links) and wait for it.
    fn stop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = Command::new("kill")
                .arg("-TERM")
                .arg(c.id().to_string())
                .status();
            if !wait_for(Duration::from_secs(5), || {
                c.try_wait().ok().flatten().is_some()
            }) {
                let _ = c.kill();
            }
            let _ = c.wait();
        }
        let _ = std::fs::remove_file(&self.a);
        let _ = std::fs::remove_file(&self.b);
    }
}

impl Drop for Pair {
    fn drop(&mut self) {
        self.stop();
    }
}

fn open_end(path: &Path) -> Box<dyn serialport::SerialPort> {
    serialport::new(path.to_string_lossy(), 9600)
        .timeout(Duration::from_millis(100))
        .open()
        .unwrap_or_else(|e| panic!("open {}: {e}", path.display()))
}

/// One row of a meter log.
#[derive(Debug, Clone, PartialEq)]
enum Row {
    Sample(f64, f64),
    Event(String),
}

fn read_log(path: &Path) -> Vec<Row> {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let mut lines = text.lines();
    match lines.next() {
        Some(h) => assert_eq!(h, "time_s,power_w,event"),
        None => return Vec::new(),
    }
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), 3, "row `{l}`");
            let t: f64 = f[0].parse().unwrap_or_else(|_| panic!("time in `{l}`"));
            if f[2].is_empty() {
                Row::Sample(t, f[1].parse().unwrap_or_else(|_| panic!("power in `{l}`")))
            } else {
                assert!(f[1].is_empty(), "event row with a power: `{l}`");
                Row::Event(f[2].to_string())
            }
        })
        .collect()
}

fn samples(rows: &[Row]) -> Vec<(f64, f64)> {
    rows.iter()
        .filter_map(|r| match r {
            Row::Sample(t, w) => Some((*t, *w)),
            Row::Event(_) => None,
        })
        .collect()
}

fn powers(rows: &[Row]) -> Vec<f64> {
    samples(rows).into_iter().map(|s| s.1).collect()
}

fn events(rows: &[Row]) -> Vec<String> {
    rows.iter()
        .filter_map(|r| match r {
            Row::Event(e) => Some(e.clone()),
            Row::Sample(..) => None,
        })
        .collect()
}

fn spawn_meter(args: &[&str], port: &Path, out: &Path) -> Child {
    bin()
        .arg("meter")
        .arg("--port")
        .arg(port)
        .arg("--out")
        .arg(out)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn morphwatt meter")
}

/// Wait for `child` to exit (killing it after `limit`); its status and stderr.
fn finish(mut child: Child, limit: Duration) -> (ExitStatus, String) {
    let mut err = child.stderr.take().expect("stderr piped");
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = err.read_to_string(&mut s);
        s
    });
    let exited = wait_for(limit, || child.try_wait().ok().flatten().is_some());
    if !exited {
        let _ = child.kill();
    }
    let status = child.wait().expect("wait");
    let stderr = reader.join().unwrap_or_default();
    assert!(
        exited,
        "morphwatt meter did not finish in {limit:?}; stderr:\n{stderr}"
    );
    (status, stderr)
}

/// [`finish`] for a run that must succeed: waits for the meter `child` (up to
/// `limit`), then stops the simulator (`stop`, joined through `sim`) and
/// asserts the meter exited 0; the rows of its log `out` and its stderr.
fn finish_ok<T>(
    child: Child,
    limit: Duration,
    stop: &AtomicBool,
    sim: JoinHandle<T>,
    out: &Path,
) -> (Vec<Row>, String) {
    let (status, stderr) = finish(child, limit);
    stop.store(true, Ordering::SeqCst);
    let _ = sim.join();
    assert!(status.success(), "exit {status:?}: {stderr}");
    (read_log(out), stderr)
}

/// A polled meter's run: `morphwatt meter --protocol PROTOCOL` (with the
/// protocol's `extra` flags) on the meter's end of `pair`, 4 samples 50 ms
/// apart with a 3 s timeout, logging to `out`, against the simulator `sim`
/// (stopped through `stop` when the meter is done). The log's rows and the
/// meter's stderr.
fn poll_4_samples(
    protocol: &str,
    extra: &[&str],
    pair: &Pair,
    out: &Path,
    stop: &AtomicBool,
    sim: JoinHandle<()>,
) -> (Vec<Row>, String) {
    let mut args = vec!["--protocol", protocol];
    args.extend_from_slice(extra);
    args.extend_from_slice(&["--samples", "4", "--interval", "0.05", "--timeout", "3"]);
    let child = spawn_meter(&args, &pair.a, out);
    finish_ok(child, Duration::from_secs(30), stop, sim, out)
}

/// The counters line `morphwatt meter: samples 5, crc_errors 1, ...`.
fn counter(stderr: &str, name: &str) -> u64 {
    let line = stderr
        .lines()
        .rev()
        .find(|l| l.contains("samples ") && l.contains("reconnects "))
        .unwrap_or_else(|| panic!("no counters in stderr:\n{stderr}"));
    let body = line.split_once(": ").map_or(line, |(_, b)| b);
    body.split(", ")
        .find_map(|kv| {
            let (k, v) = kv.split_once(' ')?;
            (k == name).then(|| v.trim().parse().ok()).flatten()
        })
        .unwrap_or_else(|| panic!("no counter {name} in `{line}`"))
}

/// CRC-16/Modbus, written out here independently of the library.
fn crc(bytes: &[u8]) -> [u8; 2] {
    let mut c: u16 = 0xFFFF;
    for &b in bytes {
        c ^= b as u16;
        for _ in 0..8 {
            let lsb = c & 1;
            c >>= 1;
            if lsb == 1 {
                c ^= 0xA001;
            }
        }
    }
    [(c & 0xFF) as u8, (c >> 8) as u8]
}

/// What a PZEM simulator answers, in turn.
#[derive(Clone, Copy)]
enum Answer {
    /// A good reply with this power (0.1 W steps).
    Good(f64),
    /// A reply whose CRC is wrong.
    BadCrc(f64),
    /// A Modbus error reply (illegal address, code 0x02).
    Exception,
}

fn pzem_frame(power_w: f64) -> Vec<u8> {
    let p = (power_w * 10.0).round() as u32;
    let (v, i, e, f, pf) = (2301u16, 1234u32, 5u32, 500u16, 95u16);
    let mut out = vec![0xF8, 0x04, 20];
    out.extend_from_slice(&v.to_be_bytes());
    for wide in [i, p, e] {
        out.extend_from_slice(&((wide & 0xFFFF) as u16).to_be_bytes());
        out.extend_from_slice(&((wide >> 16) as u16).to_be_bytes());
    }
    out.extend_from_slice(&f.to_be_bytes());
    out.extend_from_slice(&pf.to_be_bytes());
    out.extend_from_slice(&0u16.to_be_bytes());
    let c = crc(&out);
    out.extend_from_slice(&c);
    out
}

/// Run a request/response simulator on `port` until `stop`: `answer(request)`
/// gives the bytes to send for one complete request (or `None` to wait for
/// more bytes). Returns what it answered, as given by `answer`'s log.
fn simulator(
    port: PathBuf,
    stop: Arc<AtomicBool>,
    mut answer: impl FnMut(&mut Vec<u8>) -> Option<Vec<u8>> + Send + 'static,
) -> JoinHandle<()> {
    std::thread::spawn(move || {
        let mut p = open_end(&port);
        let mut buf = Vec::new();
        let mut chunk = [0u8; 64];
        while !stop.load(Ordering::SeqCst) {
            match p.read(&mut chunk) {
                Ok(n) => buf.extend_from_slice(&chunk[..n]),
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => continue,
                Err(_) => break,
            }
            while let Some(reply) = answer(&mut buf) {
                if p.write_all(&reply).and_then(|_| p.flush()).is_err() {
                    return;
                }
            }
        }
    })
}

#[test]
fn pzem_samples_crc_and_error_replies() {
    if !have_socat() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let pair = Pair::start(dir.path());
    // 7000 W needs the power's high word (70000 x 0.1 W).
    let script = [
        Answer::Good(187.5),
        Answer::BadCrc(999.9),
        Answer::Good(0.4),
        Answer::Exception,
        Answer::Good(7000.0),
        Answer::Good(2300.1),
    ];
    let sent = Arc::new(Mutex::new(Vec::new()));
    let stop = Arc::new(AtomicBool::new(false));
    let request: Vec<u8> = {
        let mut r = vec![0xF8, 0x04, 0x00, 0x00, 0x00, 0x0A];
        let c = crc(&r);
        r.extend_from_slice(&c);
        r
    };
    let bad_requests = Arc::new(Mutex::new(0usize));
    let (sent2, bad2) = (Arc::clone(&sent), Arc::clone(&bad_requests));
    let mut k = 0usize;
    let sim = simulator(pair.b.clone(), Arc::clone(&stop), move |buf| {
        if buf.len() < 8 {
            return None;
        }
        let req: Vec<u8> = buf.drain(..8).collect();
        if req != request {
            *bad2.lock().unwrap() += 1;
            buf.clear();
            return None;
        }
        let a = script
            .get(k)
            .copied()
            .unwrap_or(Answer::Good(10.0 + k as f64));
        k += 1;
        Some(match a {
            Answer::Good(w) => {
                sent2.lock().unwrap().push(w);
                pzem_frame(w)
            }
            Answer::BadCrc(w) => {
                let mut f = pzem_frame(w);
                f[24] ^= 0x5A;
                f
            }
            Answer::Exception => {
                let mut f = vec![0xF8, 0x84, 0x02];
                let c = crc(&f);
                f.extend_from_slice(&c);
                f
            }
        })
    });
    let out = dir.path().join("pzem.csv");
    let t0 = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64();
    let (rows, stderr) = poll_4_samples("pzem", &[], &pair, &out, &stop, sim);
    assert_eq!(powers(&rows), vec![187.5, 0.4, 7000.0, 2300.1], "{rows:?}");
    assert_eq!(&sent.lock().unwrap()[..4], &[187.5, 0.4, 7000.0, 2300.1]);
    assert_eq!(events(&rows), vec!["stop"]);
    assert_eq!(*bad_requests.lock().unwrap(), 0, "malformed requests");
    // Unix time stamps, in order, within the run.
    let ts: Vec<f64> = samples(&rows).iter().map(|s| s.0).collect();
    assert!(ts.windows(2).all(|w| w[0] <= w[1]), "{ts:?}");
    assert!(ts[0] >= t0 - 1.0 && ts[3] < t0 + 60.0, "{ts:?} vs {t0}");
    assert_eq!(counter(&stderr, "samples"), 4);
    assert_eq!(counter(&stderr, "crc_errors"), 1);
    assert_eq!(counter(&stderr, "device_errors"), 1);
    assert_eq!(counter(&stderr, "gaps"), 0);
}

#[test]
fn scpi_query_and_garbage() {
    if !have_socat() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let pair = Pair::start(dir.path());
    let replies = ["1.875E+02", "OVERLOAD ??", "42", "2.5e3", "9.99E-01"];
    let queries = Arc::new(Mutex::new(Vec::<String>::new()));
    let q2 = Arc::clone(&queries);
    let stop = Arc::new(AtomicBool::new(false));
    let mut k = 0usize;
    let sim = simulator(pair.b.clone(), Arc::clone(&stop), move |buf| {
        let pos = buf.iter().position(|&b| b == b'\n')?;
        let line: Vec<u8> = buf.drain(..=pos).collect();
        q2.lock()
            .unwrap()
            .push(String::from_utf8_lossy(&line).trim_end().to_string());
        let r = replies.get(k).copied().unwrap_or("1.0");
        k += 1;
        Some(format!("{r}\r\n").into_bytes())
    });
    let out = dir.path().join("scpi.csv");
    let (rows, stderr) = poll_4_samples(
        "scpi",
        &["--query", "MEAS:POW:AC?"],
        &pair,
        &out,
        &stop,
        sim,
    );
    assert_eq!(powers(&rows), vec![187.5, 42.0, 2500.0, 0.999]);
    assert_eq!(events(&rows), vec!["stop"]);
    let q = queries.lock().unwrap();
    assert!(
        q.len() >= 5 && q.iter().all(|s| s == "MEAS:POW:AC?"),
        "{q:?}"
    );
    assert_eq!(counter(&stderr, "garbage"), 1);
    assert_eq!(counter(&stderr, "samples"), 4);
}

/// A pushing meter's simulator, running: set `stop` to end it, `sent` holds
/// what it wrote, joining `thread` gives back its end of the port.
struct Pusher {
    stop: Arc<AtomicBool>,
    sent: Arc<Mutex<Vec<(f64, f64)>>>,
    thread: JoinHandle<Box<dyn serialport::SerialPort>>,
}

/// Push `timestamp,watts` lines on `port` every `period` until stopped,
/// starting at `first`, at most `limit` of them. A garbage line goes out
/// after the second sample.
fn pusher(port: PathBuf, first: f64, limit: Option<usize>, period: Duration) -> Pusher {
    let stop = Arc::new(AtomicBool::new(false));
    let sent = Arc::new(Mutex::new(Vec::new()));
    let thread = {
        let (stop, sent) = (Arc::clone(&stop), Arc::clone(&sent));
        std::thread::spawn(move || {
            let mut p = open_end(&port);
            let mut i = 0usize;
            while !stop.load(Ordering::SeqCst) {
                if limit.is_none_or(|n| i < n) {
                    let s = (first + i as f64 * 0.5, 20.0 + 1.25 * i as f64);
                    let mut line = format!("{},{}\n", s.0, s.1);
                    if i == 2 {
                        line = format!("not a sample\n{line}");
                    }
                    if p.write_all(line.as_bytes()).is_err() {
                        break;
                    }
                    sent.lock().unwrap().push(s);
                    i += 1;
                }
                std::thread::sleep(period);
            }
            p
        })
    };
    Pusher { stop, sent, thread }
}

#[test]
fn csv_stream_survives_a_disconnect() {
    if !have_socat() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let mut pair = Pair::start(dir.path());
    let out = dir.path().join("stream.csv");
    let k = 5;
    let child = spawn_meter(
        &[
            "--protocol",
            "csv",
            "--samples",
            "8",
            "--timeout",
            "1",
            "--silent-after",
            "100",
        ],
        &pair.a,
        &out,
    );
    // Phase 1: K samples, then the pty pair disappears.
    let sim1 = pusher(pair.b.clone(), 1000.0, Some(k), Duration::from_millis(30));
    assert!(
        wait_for(Duration::from_secs(15), || samples(&read_log(&out)).len()
            >= k),
        "phase 1 samples never arrived: {:?}",
        read_log(&out)
    );
    pair.stop();
    sim1.stop.store(true, Ordering::SeqCst);
    let held = sim1.thread.join().expect("pusher 1");
    drop(held);
    assert!(
        wait_for(Duration::from_secs(15), || events(&read_log(&out))
            .contains(&"gap".to_string())),
        "no gap row after the pty vanished: {:?}",
        read_log(&out)
    );
    // Phase 2: the same link names come back; the meter reconnects.
    let pair2 = Pair::start(dir.path());
    let sim2 = pusher(pair2.b.clone(), 2000.0, None, Duration::from_millis(100));
    let (rows, stderr) = finish_ok(
        child,
        Duration::from_secs(40),
        &sim2.stop,
        sim2.thread,
        &out,
    );
    let sent1 = sim1.sent.lock().unwrap().clone();
    let sent2 = sim2.sent.lock().unwrap().clone();
    assert_eq!(sent1.len(), k);
    // Everything before the disconnect, in order, then gap and reconnected,
    // then a contiguous run of the second phase's samples, then stop.
    let want_head: Vec<Row> = sent1.iter().map(|&(t, w)| Row::Sample(t, w)).collect();
    assert_eq!(&rows[..k], &want_head[..], "{rows:?}");
    assert_eq!(rows[k], Row::Event("gap".into()), "{rows:?}");
    assert_eq!(rows[k + 1], Row::Event("reconnected".into()), "{rows:?}");
    let tail = samples(&rows[k + 2..]);
    assert_eq!(tail.len(), 3, "{rows:?}");
    let first = sent2
        .iter()
        .position(|s| *s == tail[0])
        .unwrap_or_else(|| panic!("{:?} was not sent in phase 2: {sent2:?}", tail[0]));
    assert_eq!(&sent2[first..first + 3], &tail[..], "not contiguous");
    assert_eq!(rows.last(), Some(&Row::Event("stop".into())));
    assert_eq!(events(&rows), vec!["gap", "reconnected", "stop"]);
    assert_eq!(counter(&stderr, "samples"), 8);
    assert_eq!(counter(&stderr, "gaps"), 1);
    assert_eq!(counter(&stderr, "reconnects"), 1);
    assert!(counter(&stderr, "garbage") >= 1);

    // The log integrates with the outage left out.
    let v = bin().arg("integrate").arg(&out).arg("--json").json();
    assert_eq!(v["samples"], 8);
    let gaps = v["gaps"].as_array().unwrap();
    assert!(!gaps.is_empty() && gaps[0]["start_s"] == sent1[k - 1].0);
    // Phase 1: 20 .. 25 W over 2 s (trapezoid of a ramp); phase 2: 3 samples
    // 0.5 s apart on a 1.25 W/0.5 s ramp.
    let e1 = 2.0 * (20.0 + 25.0) / 2.0;
    let e2 = 1.0 * (tail[0].1 + tail[2].1) / 2.0;
    let e = v["energy_j"].as_f64().unwrap();
    assert!((e - (e1 + e2)).abs() < 1e-9, "{e} vs {}", e1 + e2);
}

#[test]
fn ctrl_c_writes_stop_and_exits_zero() {
    if !have_socat() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let pair = Pair::start(dir.path());
    let out = dir.path().join("ctrlc.csv");
    let child = spawn_meter(&["--protocol", "csv", "--timeout", "1"], &pair.a, &out);
    let sim = pusher(pair.b.clone(), 5000.0, None, Duration::from_millis(40));
    assert!(
        wait_for(Duration::from_secs(15), || samples(&read_log(&out)).len()
            >= 3),
        "no samples: {:?}",
        read_log(&out)
    );
    let kill = Command::new("kill")
        .arg("-INT")
        .arg(child.id().to_string())
        .status()
        .unwrap();
    assert!(kill.success());
    let (rows, stderr) = finish_ok(child, Duration::from_secs(15), &sim.stop, sim.thread, &out);
    assert_eq!(rows.last(), Some(&Row::Event("stop".into())), "{rows:?}");
    let got = samples(&rows);
    let sent = sim.sent.lock().unwrap();
    assert!(got.len() >= 3);
    assert_eq!(&sent[..got.len()], &got[..]);
    assert_eq!(counter(&stderr, "samples"), got.len() as u64);
}

#[test]
fn missing_port_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let port = dir.path().join("ttyUSB-nothing");
    let out = dir.path().join("log.csv");
    let child = spawn_meter(&["--protocol", "pzem"], &port, &out);
    let (status, stderr) = finish(child, Duration::from_secs(15));
    assert!(!status.success());
    assert!(
        stderr.contains("no such device") && stderr.contains("ttyUSB-nothing"),
        "{stderr}"
    );
}

#[test]
fn busy_port_is_a_clear_error() {
    if !have_socat() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let pair = Pair::start(dir.path());
    // This test holds the meter's end exclusively (TIOCEXCL + flock).
    let held = open_end(&pair.a);
    let out = dir.path().join("log.csv");
    let child = spawn_meter(&["--protocol", "scpi"], &pair.a, &out);
    let (status, stderr) = finish(child, Duration::from_secs(15));
    drop(held);
    assert!(!status.success());
    assert!(stderr.contains("busy"), "{stderr}");
}

#[test]
fn silent_meter_is_a_gap_then_reconnects() {
    if !have_socat() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let pair = Pair::start(dir.path());
    let out = dir.path().join("silent.csv");
    let child = spawn_meter(
        &[
            "--protocol",
            "csv",
            "--samples",
            "6",
            "--timeout",
            "0.2",
            "--silent-after",
            "3",
        ],
        &pair.a,
        &out,
    );
    let resume = Arc::new(AtomicBool::new(false));
    let stop = Arc::new(AtomicBool::new(false));
    let sent = Arc::new(Mutex::new(Vec::new()));
    let sim = {
        let (b, resume, stop, sent) = (
            pair.b.clone(),
            Arc::clone(&resume),
            Arc::clone(&stop),
            Arc::clone(&sent),
        );
        std::thread::spawn(move || {
            let mut p = open_end(&b);
            let mut i = 0usize;
            while !stop.load(Ordering::SeqCst) {
                // Three samples, then silence until told to go on.
                if i < 3 || resume.load(Ordering::SeqCst) {
                    let s = (300.0 + i as f64, 60.0 + i as f64);
                    if p.write_all(format!("{},{}\n", s.0, s.1).as_bytes())
                        .is_err()
                    {
                        break;
                    }
                    sent.lock().unwrap().push(s);
                    i += 1;
                }
                std::thread::sleep(Duration::from_millis(50));
            }
        })
    };
    assert!(
        wait_for(Duration::from_secs(20), || events(&read_log(&out))
            .contains(&"gap".to_string())),
        "no gap row for a silent meter: {:?}",
        read_log(&out)
    );
    resume.store(true, Ordering::SeqCst);
    let (rows, stderr) = finish_ok(child, Duration::from_secs(30), &stop, sim, &out);
    let sent = sent.lock().unwrap().clone();
    let head: Vec<Row> = sent[..3].iter().map(|&(t, w)| Row::Sample(t, w)).collect();
    assert_eq!(&rows[..3], &head[..], "{rows:?}");
    assert_eq!(rows[3], Row::Event("gap".into()), "{rows:?}");
    assert_eq!(rows[4], Row::Event("reconnected".into()), "{rows:?}");
    let tail = samples(&rows[5..]);
    assert_eq!(tail.len(), 3, "{rows:?}");
    let first = sent.iter().position(|s| *s == tail[0]).expect("sent");
    assert!(first >= 3);
    assert_eq!(&sent[first..first + 3], &tail[..]);
    assert_eq!(events(&rows), vec!["gap", "reconnected", "stop"]);
    assert_eq!(counter(&stderr, "gaps"), 1);
    assert_eq!(counter(&stderr, "reconnects"), 1);
    assert!(counter(&stderr, "timeouts") >= 3);
}

#[test]
fn bad_pzem_address_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("log.csv");
    for (addr, needle) in [("0x00", "0xF8"), ("0xF9", "0xF8"), ("300", "not a byte")] {
        let child = spawn_meter(
            &["--protocol", "pzem", "--address", addr],
            &dir.path().join("ttyX"),
            &out,
        );
        let (status, stderr) = finish(child, Duration::from_secs(15));
        assert!(!status.success(), "{addr}");
        assert!(stderr.contains(needle), "{addr}: {stderr}");
    }
    assert!(!out.exists(), "no log is created for a refused start");
}
