//! The serial port and the logging loop: open the port (8N1, exclusive,
//! with a read timeout), poll the meter ([`crate::power::frames`]) at an
//! interval, and write every sample and event to the log
//! ([`crate::power::log`]). A meter that goes silent (`silent_after`
//! consecutive timeouts) or a port that fails is a gap: one `gap` row per
//! outage, then the port is closed and reopened with exponential back-off
//! (0.25 s doubling to 8 s by default), and `reconnected` when the meter
//! answers again; `stop` when logging ends (Ctrl-C, the sample count or the
//! duration). For the CSV protocol an event row carries the last time stamp
//! the meter sent (the host clock need not match the meter's).

use super::frames::{Meter, Protocol, Reading, PZEM_GENERAL_ADDRESS};
use super::log::CsvLog;
use crate::error::{Error, Result};
use std::io;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// What happened during a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counters {
    /// Samples logged.
    pub samples: u64,
    /// PZEM frames with a CRC mismatch.
    pub crc_errors: u64,
    /// Modbus error replies.
    pub device_errors: u64,
    /// Lines or frames that were not measurements.
    pub garbage: u64,
    /// Reads that timed out.
    pub timeouts: u64,
    /// Outages (gap rows).
    pub gaps: u64,
    /// Recoveries (reconnected rows).
    pub reconnects: u64,
}

impl std::fmt::Display for Counters {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "samples {}, crc_errors {}, device_errors {}, garbage {}, timeouts {}, gaps {}, reconnects {}",
            self.samples,
            self.crc_errors,
            self.device_errors,
            self.garbage,
            self.timeouts,
            self.gaps,
            self.reconnects
        )
    }
}

/// Settings of a [`Logger`].
#[derive(Debug, Clone, PartialEq)]
pub struct MeterOptions {
    /// The serial device (`/dev/ttyUSB0`).
    pub port: String,
    /// The meter's protocol.
    pub protocol: Protocol,
    /// Baud rate (9600 for the PZEM-004T).
    pub baud: u32,
    /// Read timeout per poll.
    pub timeout: Duration,
    /// Poll period for request/response protocols (the CSV stream sets its
    /// own pace).
    pub interval: Duration,
    /// Stop after this many samples.
    pub samples: Option<u64>,
    /// Stop after this long.
    pub duration: Option<Duration>,
    /// This many consecutive timeouts make the meter silent (a gap).
    pub silent_after: u32,
    /// First reconnect delay; doubles per failed attempt.
    pub backoff_min: Duration,
    /// Longest reconnect delay.
    pub backoff_max: Duration,
}

impl MeterOptions {
    /// Check the options: a PZEM address of 0xF8 (the general address) or in
    /// 0x01-0xF7, a baud rate above 0, a positive read timeout, a positive
    /// first reconnect delay (0 would retry a lost port without pause) and a
    /// longest delay not below it (durations in s). The error is an
    /// [`Error::InvalidSetting`] naming the field (`protocol`, `baud`,
    /// `timeout`, `backoff_min`, `backoff_max`). [`Logger::open`] calls it
    /// first, before opening the port.
    pub fn validate(&self) -> Result<()> {
        if let Protocol::Pzem { address } = self.protocol {
            if !(address == PZEM_GENERAL_ADDRESS || (0x01..=0xF7).contains(&address)) {
                return Err(Error::setting(
                    "protocol",
                    format!("PZEM address {address:#04x} is neither 0xF8 nor in 0x01-0xF7"),
                ));
            }
        }
        if self.baud == 0 {
            return Err(Error::setting("baud", "the baud rate must be positive"));
        }
        if self.timeout.is_zero() {
            return Err(Error::setting("timeout", "the timeout must be positive"));
        }
        if self.backoff_min.is_zero() {
            return Err(Error::setting(
                "backoff_min",
                "the first reconnect delay must be positive",
            ));
        }
        if self.backoff_max < self.backoff_min {
            return Err(Error::setting(
                "backoff_max",
                format!(
                    "the longest reconnect delay {:?} is below the first {:?}",
                    self.backoff_max, self.backoff_min
                ),
            ));
        }
        Ok(())
    }

    /// Defaults for `port` and `protocol`: 9600 baud, 1 s timeout and
    /// interval, silent after 3 timeouts, back-off 0.25 s to 8 s, no limit.
    pub fn new(port: &str, protocol: Protocol) -> Self {
        MeterOptions {
            port: port.to_string(),
            protocol,
            baud: 9600,
            timeout: Duration::from_secs(1),
            interval: Duration::from_secs(1),
            samples: None,
            duration: None,
            silent_after: 3,
            backoff_min: Duration::from_millis(250),
            backoff_max: Duration::from_secs(8),
        }
    }
}

/// Open `path` as 8N1 at `baud` with read timeout `timeout`, exclusively.
///
/// Errors: `Error::Device` naming the port: "no such device" when it does not
/// exist, "busy" when another process holds it exclusively, else the
/// system's message.
pub fn open_port(
    path: &str,
    baud: u32,
    timeout: Duration,
) -> Result<Box<dyn serialport::SerialPort>> {
    let device = |message: String| Error::Device {
        device: path.to_string(),
        message,
    };
    if !Path::new(path).exists() {
        return Err(device("no such device".into()));
    }
    serialport::new(path, baud)
        .data_bits(serialport::DataBits::Eight)
        .parity(serialport::Parity::None)
        .stop_bits(serialport::StopBits::One)
        .flow_control(serialport::FlowControl::None)
        .timeout(timeout)
        .open()
        .map_err(|e| match e.kind() {
            serialport::ErrorKind::NoDevice if Path::new(path).exists() => device(format!(
                "busy: another process holds the port exclusively ({})",
                e.description
            )),
            serialport::ErrorKind::Io(io::ErrorKind::NotFound)
            | serialport::ErrorKind::NoDevice => device("no such device".into()),
            _ => device(e.description),
        })
}

/// Unix time now, as the log writes it (ms resolution).
fn unix_now() -> String {
    let t = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0);
    format!("{t:.3}")
}

/// Runs a meter: owns the port, the log, the back-off, the counters and the
/// stop flag.
pub struct Logger {
    opts: MeterOptions,
    meter: Meter,
    port: Option<Box<dyn serialport::SerialPort>>,
    log: CsvLog,
    backoff: Duration,
    counters: Counters,
    stop: Arc<AtomicBool>,
    last_meter_time: Option<f64>,
}

impl Logger {
    /// Open the port and the log. The port must open now: a missing or busy
    /// port is an `Error::Device` (later failures are gaps). `stop` ends
    /// [`Logger::run`] when set (e.g. from a Ctrl-C handler).
    pub fn open(opts: MeterOptions, log_path: &Path, stop: Arc<AtomicBool>) -> Result<Logger> {
        opts.validate()?;
        let port = open_port(&opts.port, opts.baud, opts.timeout)?;
        let log = CsvLog::open(log_path)?;
        Ok(Logger {
            meter: Meter::new(opts.protocol.clone()),
            backoff: opts.backoff_min,
            opts,
            port: Some(port),
            log,
            counters: Counters::default(),
            stop,
            last_meter_time: None,
        })
    }

    /// The counters so far.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    fn event_time(&self) -> String {
        match self.last_meter_time {
            Some(t) => format!("{t}"),
            None => unix_now(),
        }
    }

    fn stopping(&self) -> bool {
        self.stop.load(Ordering::SeqCst)
    }

    /// Sleep `d`, in short slices, ending early on stop or at `end`.
    fn sleep(&self, d: Duration, end: Option<Instant>) {
        let until = Instant::now() + d;
        let until = end.map_or(until, |e| e.min(until));
        while !self.stopping() {
            let now = Instant::now();
            if now >= until {
                break;
            }
            std::thread::sleep((until - now).min(Duration::from_millis(50)));
        }
    }

    /// Close the port and wait the back-off before the next attempt.
    fn lose_port(&mut self, down: &mut bool, end: Option<Instant>) -> Result<()> {
        self.port = None;
        self.meter.reset();
        if !*down {
            *down = true;
            self.counters.gaps += 1;
            let t = self.event_time();
            self.log.event(&t, "gap")?;
        }
        self.sleep(self.backoff, end);
        self.backoff = (self.backoff * 2).min(self.opts.backoff_max);
        Ok(())
    }

    /// Log until the stop flag, the sample count or the duration ends it;
    /// then write a `stop` row. Returns the counters. Errors: only the log
    /// file failing (the meter failing is a gap).
    pub fn run(&mut self) -> Result<Counters> {
        let end = self.opts.duration.map(|d| Instant::now() + d);
        let mut down = false;
        let mut silent = 0u32;
        loop {
            if self.stopping()
                || self
                    .opts
                    .samples
                    .is_some_and(|n| self.counters.samples >= n)
                || end.is_some_and(|e| Instant::now() >= e)
            {
                break;
            }
            if self.port.is_none() {
                match open_port(&self.opts.port, self.opts.baud, self.opts.timeout) {
                    Ok(p) => {
                        self.port = Some(p);
                        self.meter.reset();
                    }
                    Err(_) => {
                        self.lose_port(&mut down, end)?;
                        continue;
                    }
                }
            }
            let tick = Instant::now();
            let request = self.opts.protocol.is_request_response();
            let got = match self.port.as_mut() {
                Some(port) => {
                    if request {
                        // Drop stale input (a late reply to an earlier poll).
                        let _ = port.clear(serialport::ClearBuffer::Input);
                        self.meter.reset();
                    }
                    self.meter.poll_once(port.as_mut())
                }
                None => continue,
            };
            match got {
                Ok(Reading::Sample {
                    power_w,
                    meter_time_s,
                }) => {
                    silent = 0;
                    self.backoff = self.opts.backoff_min;
                    if down {
                        down = false;
                        self.counters.reconnects += 1;
                        let t = self.event_time();
                        self.log.event(&t, "reconnected")?;
                    }
                    let time = match meter_time_s {
                        Some(t) => {
                            self.last_meter_time = Some(t);
                            format!("{t}")
                        }
                        None => unix_now(),
                    };
                    self.log.sample(&time, power_w)?;
                    self.counters.samples += 1;
                }
                Ok(Reading::Timeout) => {
                    self.counters.timeouts += 1;
                    silent += 1;
                    if silent >= self.opts.silent_after.max(1) {
                        silent = 0;
                        self.lose_port(&mut down, end)?;
                        continue;
                    }
                }
                Ok(Reading::CrcError) => self.counters.crc_errors += 1,
                Ok(Reading::DeviceError(_)) => self.counters.device_errors += 1,
                Ok(Reading::Garbage) => self.counters.garbage += 1,
                Ok(Reading::Interrupted) => continue,
                Err(_) => {
                    silent = 0;
                    self.lose_port(&mut down, end)?;
                    continue;
                }
            }
            if request {
                let next = tick + self.opts.interval;
                self.sleep(next.saturating_duration_since(Instant::now()), end);
            }
        }
        let t = self.event_time();
        self.log.event(&t, "stop")?;
        Ok(self.counters)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_port_is_a_device_error() {
        let e = open_port(
            "/dev/morphwatt-no-such-tty",
            9600,
            Duration::from_millis(100),
        )
        .err()
        .unwrap();
        assert!(
            matches!(&e, Error::Device { message, .. } if message.contains("no such device")),
            "{e}"
        );
    }
}
