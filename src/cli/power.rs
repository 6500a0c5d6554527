//! Measured power: `meter` (log a live power meter on a serial port) and
//! `integrate` (the energy of a power log, Eq 29, in total, per layer, and
//! against a G-code estimate).

use crate::args::MAX_SIDE_FILE_BYTES;
use crate::output::{emit, ln, note};
use clap::ValueEnum;
use morphwatt::energy::gcode::{estimate_file, GcodeOptions};
use morphwatt::power::{read_layer_times, Gap, LayerEnergy, Options, PowerLog};
use morphwatt::power::{Logger, MeterOptions, Protocol};
use morphwatt::{Error, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Duration;

#[derive(Clone, Copy, ValueEnum)]
enum ProtocolArg {
    /// PZEM-004T v3.0, Modbus-RTU (9600 8N1).
    Pzem,
    /// SCPI power analyser: a query line, one reply line in W.
    Scpi,
    /// The meter pushes `timestamp,watts` lines.
    Csv,
}

/// Log a live power meter on a serial port to an append-only CSV file
/// (`time_s,power_w,event`): PZEM-004T (Modbus-RTU), SCPI analysers, or
/// streamed `timestamp,watts` lines. An unplugged or silent meter becomes
/// a `gap` row and is reopened with back-off (`reconnected` when it
/// answers again); Ctrl-C ends cleanly with a `stop` row. Counters go to
/// stderr at the end.
#[derive(clap::Args)]
pub struct MeterArgs {
    /// Serial device (e.g. /dev/ttyUSB0).
    #[arg(long)]
    port: String,
    /// The meter's protocol.
    #[arg(long, value_enum)]
    protocol: ProtocolArg,
    /// The log file (appended to; created with a header when new or empty).
    #[arg(long)]
    out: PathBuf,
    /// Poll period, s (PZEM, SCPI; the CSV stream sets its own pace).
    #[arg(long, default_value_t = 1.0)]
    interval: f64,
    /// Stop after this many samples.
    #[arg(long)]
    samples: Option<u64>,
    /// Stop after this many seconds.
    #[arg(long)]
    duration: Option<f64>,
    /// Baud rate.
    #[arg(long, default_value_t = 9600)]
    baud: u32,
    /// PZEM slave address: 0xF8 (general) or 1-247; decimal or 0x hex.
    #[arg(long, default_value = "0xF8")]
    address: String,
    /// SCPI query line.
    #[arg(long, default_value = morphwatt::power::DEFAULT_SCPI_QUERY)]
    query: String,
    /// Read timeout per poll, s.
    #[arg(long, default_value_t = 1.0)]
    timeout: f64,
    /// Consecutive timeouts after which the meter counts as silent (a gap).
    #[arg(long, default_value_t = 3)]
    silent_after: u32,
}

/// `v` seconds as a duration; `what` names the flag in the error.
fn seconds(v: f64, what: &str) -> Result<Duration> {
    if !(0.0..1e9).contains(&v) {
        return Err(Error::InvalidArgument(format!(
            "{what} must be a non-negative number of seconds, got {v}"
        )));
    }
    Ok(Duration::from_secs_f64(v))
}

/// A PZEM slave address: decimal or 0x hex.
fn parse_address(s: &str) -> Result<u8> {
    let t = s.trim();
    let v = match t.strip_prefix("0x").or_else(|| t.strip_prefix("0X")) {
        Some(h) => u8::from_str_radix(h, 16),
        None => t.parse::<u8>(),
    };
    v.map_err(|_| {
        Error::InvalidArgument(format!("--address `{s}` is not a byte (decimal or 0x hex)"))
    })
}

pub fn run_meter(a: &MeterArgs) -> Result<()> {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;
    let protocol = match a.protocol {
        ProtocolArg::Pzem => Protocol::Pzem {
            address: parse_address(&a.address)?,
        },
        ProtocolArg::Scpi => Protocol::Scpi {
            query: a.query.clone(),
        },
        ProtocolArg::Csv => Protocol::Csv,
    };
    let mut opts = MeterOptions::new(&a.port, protocol);
    opts.baud = a.baud;
    opts.interval = seconds(a.interval, "--interval")?;
    opts.timeout = seconds(a.timeout, "--timeout")?;
    opts.samples = a.samples;
    opts.duration = a.duration.map(|d| seconds(d, "--duration")).transpose()?;
    opts.silent_after = a.silent_after.max(1);
    opts.validate()?;
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst))
        .map_err(|e| Error::InvalidArgument(format!("cannot install the Ctrl-C handler: {e}")))?;
    let mut logger = Logger::open(opts, &a.out, stop)?;
    note(
        "meter",
        &format!("logging {} to {} (Ctrl-C to stop)", a.port, a.out.display()),
    );
    let result = logger.run();
    note("meter", &logger.counters().to_string());
    result.map(|_| ())
}

/// Total energy of a power log by trapezoidal integration (Eq 29), with
/// gaps left out and reported; with --layers, the measured energy per
/// layer.
#[derive(clap::Args)]
pub struct IntegrateArgs {
    /// Power log: the meter's `time_s,power_w,event` CSV, or plain `t,w` rows.
    log: PathBuf,
    /// Intervals longer than this (s) are gaps (default: 10 x the median
    /// sampling interval).
    #[arg(long)]
    max_gap: Option<f64>,
    /// Integrate linearly across gaps (they are still reported).
    #[arg(long)]
    bridge_gaps: bool,
    /// Layer start times: one time (s) per line, or CSV `layer,time_s`.
    #[arg(long, conflicts_with = "gcode")]
    layers: Option<PathBuf>,
    /// The printed G-code: its layers (start times from the estimate, from
    /// --start on) are measured in the log and set beside the energy the
    /// estimate predicts for each.
    #[arg(long)]
    gcode: Option<PathBuf>,
    /// With --gcode, when the job started, in the log's time (default: the
    /// log's first sample).
    #[arg(long, requires = "gcode", allow_hyphen_values = true)]
    start: Option<f64>,
    /// With --gcode, the printer profile of the prediction.
    #[arg(long, requires = "gcode", default_value = "mk3s")]
    printer: String,
    /// With --gcode, the material of the prediction.
    #[arg(long, requires = "gcode", default_value = "pla")]
    material: String,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
}

/// One layer measured against its prediction (J; times in the log's s).
#[derive(Serialize)]
struct LayerComparison {
    index: usize,
    z: f64,
    start_s: f64,
    end_s: f64,
    measured_j: f64,
    predicted_j: f64,
    /// measured / predicted - 1 (null when nothing is predicted).
    relative_error: f64,
}

/// The log set beside a G-code estimate.
#[derive(Serialize)]
struct Comparison {
    gcode: String,
    start_s: f64,
    first_layer_s: f64,
    predicted_energy_j: f64,
    predicted_time_s: f64,
    layers: Vec<LayerComparison>,
}

/// What `integrate` reports (J, s, W).
#[derive(Serialize)]
struct IntegrateReport {
    file: String,
    energy_j: f64,
    energy_kwh: f64,
    duration_s: f64,
    covered_s: f64,
    samples: usize,
    mean_power_w: f64,
    max_gap_s: f64,
    bridged: bool,
    gaps: Vec<Gap>,
    torn_rows: Vec<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    layers: Option<Vec<LayerEnergy>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    predicted: Option<Comparison>,
}

/// Measured against predicted energy per layer: the G-code estimate's layers,
/// started at `start` plus the estimate's time before its first layer.
fn measured_vs_predicted(
    log: &PowerLog,
    opts: &Options,
    source: &str,
    gcode: &Path,
    start: Option<f64>,
    printer: &str,
    material: &str,
) -> Result<Comparison> {
    let e = estimate_file(gcode, &GcodeOptions::named(printer, material)?)?;
    let t0 = match start {
        Some(t) if t.is_finite() => t,
        Some(t) => {
            return Err(Error::InvalidArgument(format!(
                "--start {t} is not a finite time"
            )))
        }
        None => log.samples.first().map_or(0.0, |s| s.0),
    };
    let layer_time: f64 = e.layers.iter().map(|l| l.time_s).sum();
    let prelude = (e.time_s + e.heat_wait_s - layer_time).max(0.0);
    let mut at = t0 + prelude;
    let mut starts = Vec::with_capacity(e.layers.len());
    for l in &e.layers {
        starts.push((l.index as u64, at));
        at += l.time_s;
    }
    // Each layer from its start to the next one's; the last to the predicted
    // end of the job (not the end of the log: idling afterwards is no layer).
    let mut bounds: Vec<f64> = starts.iter().map(|s| s.1).collect();
    bounds.push(at);
    let measured = if starts.is_empty() {
        Vec::new()
    } else {
        log.windows(&bounds, opts, source)?
    };
    let layers = measured
        .iter()
        .zip(&e.layers)
        .enumerate()
        .map(|(k, (&m, p))| {
            let predicted = p.energy.total_j();
            LayerComparison {
                index: p.index,
                z: p.z,
                start_s: bounds[k],
                end_s: bounds[k + 1],
                measured_j: m,
                predicted_j: predicted,
                relative_error: if predicted > 0.0 {
                    m / predicted - 1.0
                } else {
                    f64::NAN
                },
            }
        })
        .collect();
    Ok(Comparison {
        gcode: gcode.display().to_string(),
        start_s: t0,
        first_layer_s: t0 + prelude,
        predicted_energy_j: e.energy.total_j(),
        predicted_time_s: e.time_s + e.heat_wait_s,
        layers,
    })
}

pub fn run_integrate(a: &IntegrateArgs) -> Result<()> {
    let source = a.log.display().to_string();
    let log = PowerLog::load(&a.log)?;
    let opts = Options {
        max_gap_s: a.max_gap,
        bridge_gaps: a.bridge_gaps,
    };
    let r = log.integrate(&opts, &source)?;
    let layers = match &a.layers {
        Some(p) => {
            let text = morphwatt::file::read_text(p, MAX_SIDE_FILE_BYTES, "layer times file")?;
            let starts = read_layer_times(&text, &p.display().to_string())?;
            Some(log.layers(&starts, &opts, &source)?)
        }
        None => None,
    };
    let predicted = match &a.gcode {
        Some(g) => Some(measured_vs_predicted(
            &log,
            &opts,
            &source,
            g,
            a.start,
            &a.printer,
            &a.material,
        )?),
        None => None,
    };
    let rep = IntegrateReport {
        file: source,
        energy_j: r.energy_j,
        energy_kwh: r.energy_kwh(),
        duration_s: r.duration_s,
        covered_s: r.covered_s,
        samples: r.samples,
        mean_power_w: r.mean_power_w(),
        max_gap_s: r.max_gap_s,
        bridged: a.bridge_gaps,
        gaps: r.gaps.clone(),
        torn_rows: log.torn.clone(),
        layers,
        predicted,
    };
    emit(a.json, &rep, || integrate_text(&rep))
}

fn integrate_text(r: &IntegrateReport) -> String {
    let mut t = String::new();
    ln!(
        t,
        "{}: {:.3} J ({:.6} kWh) over {:.3} s ({:.3} s covered, {} samples, mean {:.3} W)",
        r.file,
        r.energy_j,
        r.energy_kwh,
        r.duration_s,
        r.covered_s,
        r.samples,
        r.mean_power_w
    );
    for g in &r.gaps {
        ln!(
            t,
            "  gap {:.3} .. {:.3} s ({:.3} s, {}{})",
            g.start_s,
            g.end_s,
            g.end_s - g.start_s,
            if g.marked {
                "marked in the log"
            } else {
                "longer than the threshold"
            },
            if r.bridged {
                ", bridged"
            } else {
                ", not integrated"
            }
        );
    }
    for e in r.layers.iter().flatten() {
        ln!(
            t,
            "  layer {:>4}: {:.3} .. {:.3} s  {:.3} J",
            e.index,
            e.start_s,
            e.end_s,
            e.energy_j
        );
    }
    if let Some(c) = &r.predicted {
        ln!(
            t,
            "  predicted from {}: {:.3} J over {:.3} s; per layer measured / predicted:",
            c.gcode,
            c.predicted_energy_j,
            c.predicted_time_s
        );
        for l in &c.layers {
            ln!(
                t,
                "  layer {:>4}: {:.3} .. {:.3} s  {:.3} J measured, {:.3} J predicted ({:+.1} %)",
                l.index,
                l.start_s,
                l.end_s,
                l.measured_j,
                l.predicted_j,
                100.0 * l.relative_error
            );
        }
    }
    t
}
