//! The meters' protocols, byte for byte: the measured side of Eq 29 starts
//! here.
//!
//! * **PZEM-004T v3.0** (9600 8N1, Modbus-RTU): each poll sends *read input
//!   registers* (function 0x04) from register 0x0000, count 10, to the slave
//!   address (0xF8, the general address, or 0x01-0xF7). The reply is the
//!   address, 0x04, a byte count of 20, ten big-endian registers and the
//!   CRC-16/Modbus (low byte first): voltage (0.1 V), current (32 bit, 0.001
//!   A, low word first), power (32 bit, 0.1 W, low word first), energy (32
//!   bit, 1 Wh, low word first), frequency (0.1 Hz), power factor (0.01),
//!   alarm (0xFFFF on). Error replies (function 0x84) and CRC mismatches are
//!   skipped and counted.
//! * **SCPI** power analysers: each poll writes a query line (default
//!   `:MEAS:POW?`) and reads one line holding the power in W (`187.5`,
//!   `1.875E+02`); other lines are skipped and counted as garbage.
//! * **CSV stream**: the meter pushes lines `timestamp,watts` (timestamp in
//!   s) at its own pace; other lines are garbage. The log keeps the meter's
//!   time stamps.
//!
//! [`Meter::poll_once`] runs one exchange over any `Read + Write` (a serial
//! port from [`crate::power::port`], or memory in tests).

use std::io::{self, Read, Write};

/// The PZEM-004T's general (broadcast-to-one) slave address.
pub const PZEM_GENERAL_ADDRESS: u8 = 0xF8;
/// The SCPI query sent by default.
pub const DEFAULT_SCPI_QUERY: &str = ":MEAS:POW?";
/// Longest line a line protocol accepts before it discards the buffer.
pub const MAX_LINE_BYTES: usize = 4096;
/// Length of a PZEM measurement reply: address, function, byte count, 20
/// data bytes, CRC.
const PZEM_REPLY_LEN: usize = 25;
/// Length of a Modbus error reply: address, function | 0x80, code, CRC.
const MODBUS_ERROR_LEN: usize = 5;

/// How to talk to the meter.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Protocol {
    /// PZEM-004T v3.0 over Modbus-RTU, at this slave address.
    Pzem {
        /// 0xF8 (general) or 0x01-0xF7.
        address: u8,
    },
    /// A SCPI analyser: write `query` (a newline is appended), read one line.
    Scpi {
        /// The query line, e.g. `:MEAS:POW?`.
        query: String,
    },
    /// The meter pushes `timestamp,watts` lines.
    Csv,
}

impl Protocol {
    /// Whether each poll sends a request (PZEM, SCPI) rather than waiting for
    /// pushed lines (CSV).
    pub fn is_request_response(&self) -> bool {
        !matches!(self, Protocol::Csv)
    }
}

/// CRC-16/Modbus: reflected polynomial 0xA001, initial value 0xFFFF (sent
/// low byte first).
pub fn crc16_modbus(bytes: &[u8]) -> u16 {
    let mut crc: u16 = 0xFFFF;
    for &b in bytes {
        crc ^= u16::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xA001
            } else {
                crc >> 1
            };
        }
    }
    crc
}

/// The PZEM request: read 10 input registers from 0x0000 at `address`,
/// CRC appended (low byte first).
pub fn pzem_request(address: u8) -> [u8; 8] {
    let mut f = [address, 0x04, 0x00, 0x00, 0x00, 0x0A, 0, 0];
    let crc = crc16_modbus(&f[..6]);
    f[6..].copy_from_slice(&crc.to_le_bytes());
    f
}

/// One PZEM-004T measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PzemReading {
    /// Voltage (V).
    pub voltage_v: f64,
    /// Current (A).
    pub current_a: f64,
    /// Active power (W).
    pub power_w: f64,
    /// Accumulated active energy (Wh).
    pub energy_wh: u32,
    /// Line frequency (Hz).
    pub frequency_hz: f64,
    /// Power factor (0-1).
    pub power_factor: f64,
    /// The over-power alarm is on.
    pub alarm: bool,
}

/// Why a PZEM frame was not a measurement.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameError {
    /// The CRC does not match the frame.
    Crc,
    /// A Modbus error reply (function | 0x80) with this exception code.
    Exception(u8),
    /// Wrong length, address, function or byte count.
    Malformed,
}

/// Decode a PZEM reply `frame` (address .. CRC). `expected` is the address
/// polled: a reply must carry it unless it was the general address 0xF8.
pub fn decode_pzem(frame: &[u8], expected: u8) -> std::result::Result<PzemReading, FrameError> {
    if frame.len() < MODBUS_ERROR_LEN {
        return Err(FrameError::Malformed);
    }
    let (body, crc) = frame.split_at(frame.len() - 2);
    if crc16_modbus(body) != u16::from_le_bytes([crc[0], crc[1]]) {
        return Err(FrameError::Crc);
    }
    if expected != PZEM_GENERAL_ADDRESS && frame[0] != expected {
        return Err(FrameError::Malformed);
    }
    if frame[1] == 0x84 && frame.len() == MODBUS_ERROR_LEN {
        return Err(FrameError::Exception(frame[2]));
    }
    if frame[1] != 0x04 || frame[2] != 20 || frame.len() != PZEM_REPLY_LEN {
        return Err(FrameError::Malformed);
    }
    let reg = |i: usize| u32::from(u16::from_be_bytes([frame[3 + 2 * i], frame[4 + 2 * i]]));
    let wide = |i: usize| reg(i) | (reg(i + 1) << 16);
    Ok(PzemReading {
        voltage_v: f64::from(reg(0)) / 10.0,
        current_a: f64::from(wide(1)) / 1000.0,
        power_w: f64::from(wide(3)) / 10.0,
        energy_wh: wide(5),
        frequency_hz: f64::from(reg(7)) / 10.0,
        power_factor: f64::from(reg(8)) / 100.0,
        alarm: reg(9) != 0,
    })
}

/// The power (W) in a SCPI reply line: one finite number (`187.5`,
/// `1.875E+02`, optionally followed by a unit `W`); `None` for anything else.
pub fn parse_scpi_power(line: &str) -> Option<f64> {
    let s = line.trim();
    let s = s
        .strip_suffix('W')
        .or_else(|| s.strip_suffix('w'))
        .unwrap_or(s)
        .trim_end();
    let v: f64 = s.parse().ok()?;
    v.is_finite().then_some(v)
}

/// `timestamp,watts` from a streamed line (both finite); `None` otherwise.
pub fn parse_stream_line(line: &str) -> Option<(f64, f64)> {
    let mut it = line.trim().split(',');
    let t: f64 = it.next()?.trim().parse().ok()?;
    let w: f64 = it.next()?.trim().parse().ok()?;
    if it.next().is_some() || !t.is_finite() || !w.is_finite() {
        return None;
    }
    Some((t, w))
}

/// What one poll got.
#[derive(Debug, Clone, PartialEq)]
pub enum Reading {
    /// A measurement: power (W) and, for the CSV protocol, the meter's time
    /// stamp (s).
    Sample {
        /// Power (W).
        power_w: f64,
        /// The meter's own time stamp (CSV stream only).
        meter_time_s: Option<f64>,
    },
    /// A PZEM frame with a wrong CRC.
    CrcError,
    /// A Modbus error reply with this exception code.
    DeviceError(u8),
    /// A line or frame that is not a measurement.
    Garbage,
    /// Nothing (or not enough) arrived within the read timeout.
    Timeout,
    /// A signal interrupted the read (check the stop flag, then poll again).
    Interrupted,
}

/// The protocol state of one meter: [`Meter::poll_once`] over any `Read +
/// Write` (a serial port, or an in-memory buffer in tests).
#[derive(Debug, Clone)]
pub struct Meter {
    protocol: Protocol,
    buf: Vec<u8>,
}

enum Fill {
    Done,
    Timeout,
    Interrupted,
}

impl Meter {
    /// A meter speaking `protocol`.
    pub fn new(protocol: Protocol) -> Self {
        Meter {
            protocol,
            buf: Vec::new(),
        }
    }

    /// The protocol.
    pub fn protocol(&self) -> &Protocol {
        &self.protocol
    }

    /// Forget buffered input (after a reconnect, or before a request).
    pub fn reset(&mut self) {
        self.buf.clear();
    }

    /// Read until the buffer holds `n` bytes. Each read may block for the
    /// port's timeout; a timeout, or end of input, ends the attempt.
    fn fill<R: Read + ?Sized>(&mut self, io: &mut R, n: usize) -> io::Result<Fill> {
        let mut chunk = [0u8; 256];
        while self.buf.len() < n {
            let want = (n - self.buf.len()).min(chunk.len());
            match io.read(&mut chunk[..want]) {
                Ok(0) => return Ok(Fill::Timeout),
                Ok(k) => self.buf.extend_from_slice(&chunk[..k]),
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock
                    ) =>
                {
                    return Ok(Fill::Timeout)
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => return Ok(Fill::Interrupted),
                Err(e) => return Err(e),
            }
        }
        Ok(Fill::Done)
    }

    /// The next complete line (without its terminator), reading as needed.
    fn line<R: Read + ?Sized>(
        &mut self,
        io: &mut R,
    ) -> io::Result<std::result::Result<Vec<u8>, Reading>> {
        let mut chunk = [0u8; 256];
        loop {
            if let Some(pos) = self.buf.iter().position(|&b| b == b'\n') {
                let mut line: Vec<u8> = self.buf.drain(..=pos).collect();
                line.pop();
                if line.last() == Some(&b'\r') {
                    line.pop();
                }
                return Ok(Ok(line));
            }
            if self.buf.len() > MAX_LINE_BYTES {
                self.buf.clear();
                return Ok(Err(Reading::Garbage));
            }
            match io.read(&mut chunk) {
                Ok(0) => return Ok(Err(Reading::Timeout)),
                Ok(k) => self.buf.extend_from_slice(&chunk[..k]),
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock
                    ) =>
                {
                    return Ok(Err(Reading::Timeout))
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {
                    return Ok(Err(Reading::Interrupted))
                }
                Err(e) => return Err(e),
            }
        }
    }

    /// One poll: for PZEM and SCPI write the request and read the reply; for
    /// the CSV stream read the next line. Lines already buffered are used
    /// first (call [`Meter::reset`] to drop stale input). An `Err` is a port failure (write
    /// or read error other than a timeout): the device is gone.
    pub fn poll_once<RW: Read + Write + ?Sized>(&mut self, io: &mut RW) -> io::Result<Reading> {
        match &self.protocol {
            Protocol::Pzem { address } => {
                let address = *address;
                self.buf.clear();
                io.write_all(&pzem_request(address))?;
                io.flush()?;
                match self.fill(io, 3)? {
                    Fill::Done => {}
                    Fill::Timeout if self.buf.is_empty() => return Ok(Reading::Timeout),
                    Fill::Timeout => {
                        self.buf.clear();
                        return Ok(Reading::Garbage);
                    }
                    Fill::Interrupted => return Ok(Reading::Interrupted),
                }
                let total = if self.buf[1] & 0x80 != 0 {
                    MODBUS_ERROR_LEN
                } else if self.buf[1] == 0x04 && self.buf[2] == 20 {
                    PZEM_REPLY_LEN
                } else {
                    self.buf.clear();
                    return Ok(Reading::Garbage);
                };
                match self.fill(io, total)? {
                    Fill::Done => {}
                    Fill::Timeout => {
                        self.buf.clear();
                        return Ok(Reading::Garbage);
                    }
                    Fill::Interrupted => {
                        self.buf.clear();
                        return Ok(Reading::Interrupted);
                    }
                }
                let frame = std::mem::take(&mut self.buf);
                Ok(match decode_pzem(&frame, address) {
                    Ok(r) => Reading::Sample {
                        power_w: r.power_w,
                        meter_time_s: None,
                    },
                    Err(FrameError::Crc) => Reading::CrcError,
                    Err(FrameError::Exception(code)) => Reading::DeviceError(code),
                    Err(FrameError::Malformed) => Reading::Garbage,
                })
            }
            Protocol::Scpi { query } => {
                let mut q = query.clone().into_bytes();
                q.push(b'\n');
                io.write_all(&q)?;
                io.flush()?;
                Ok(match self.line(io)? {
                    Ok(line) => match std::str::from_utf8(&line).ok().and_then(parse_scpi_power) {
                        Some(p) => Reading::Sample {
                            power_w: p,
                            meter_time_s: None,
                        },
                        None => Reading::Garbage,
                    },
                    Err(r) => r,
                })
            }
            Protocol::Csv => Ok(match self.line(io)? {
                Ok(line) => {
                    let text = String::from_utf8_lossy(&line);
                    if text.trim().is_empty() {
                        // A bare line terminator (e.g. "\r\n" split): not data.
                        Reading::Garbage
                    } else {
                        match parse_stream_line(&text) {
                            Some((t, w)) => Reading::Sample {
                                power_w: w,
                                meter_time_s: Some(t),
                            },
                            None => Reading::Garbage,
                        }
                    }
                }
                Err(r) => r,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An in-memory port: reads come from `input`, writes go to `output`.
    struct Mem {
        input: io::Cursor<Vec<u8>>,
        output: Vec<u8>,
    }

    impl Mem {
        fn new(input: &[u8]) -> Self {
            Mem {
                input: io::Cursor::new(input.to_vec()),
                output: Vec::new(),
            }
        }
    }

    impl Read for Mem {
        fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
            self.input.read(buf)
        }
    }

    impl Write for Mem {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            self.output.extend_from_slice(buf);
            Ok(buf.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn crc_check_value() {
        // The CRC-16/MODBUS catalogue check value.
        assert_eq!(crc16_modbus(b"123456789"), 0x4B37);
    }

    #[test]
    fn crc_of_published_request() {
        // Modbus "read holding registers" example from the Modbus over serial
        // line guide: 01 03 00 00 00 0A -> CRC C5 CD (low byte first).
        let f = [0x01u8, 0x03, 0x00, 0x00, 0x00, 0x0A];
        assert_eq!(crc16_modbus(&f).to_le_bytes(), [0xC5, 0xCD]);
        // A frame with its CRC appended has CRC 0.
        let r = pzem_request(0xF8);
        assert_eq!(&r[..6], &[0xF8, 0x04, 0x00, 0x00, 0x00, 0x0A]);
        assert_eq!(crc16_modbus(&r), 0);
    }

    /// A hand-built reply: 230.0 V, 1.234 A (0x000004D2), 283.8 W
    /// (0x00000B16), 70000 Wh (0x00011170: high word 1), 50.0 Hz, pf 0.95,
    /// no alarm.
    fn sample_reply() -> Vec<u8> {
        let mut f = vec![
            0xF8, 0x04, 0x14, // address, function, byte count
            0x08, 0xFC, // 2300 = 230.0 V
            0x04, 0xD2, 0x00, 0x00, // current low, high
            0x0B, 0x16, 0x00, 0x00, // power low, high
            0x11, 0x70, 0x00, 0x01, // energy low, high
            0x01, 0xF4, // 500 = 50.0 Hz
            0x00, 0x5F, // 95
            0x00, 0x00, // alarm off
        ];
        let crc = crc16_modbus(&f);
        f.extend_from_slice(&crc.to_le_bytes());
        f
    }

    #[test]
    fn decode_known_frame() {
        let r = decode_pzem(&sample_reply(), 0xF8).unwrap();
        assert_eq!(r.voltage_v, 230.0);
        assert_eq!(r.current_a, 1.234);
        assert_eq!(r.power_w, 283.8);
        assert_eq!(r.energy_wh, 70000);
        assert_eq!(r.frequency_hz, 50.0);
        assert_eq!(r.power_factor, 0.95);
        assert!(!r.alarm);
        // High words count.
        let mut f = sample_reply();
        f[11] = 0x00;
        f[12] = 0x01; // power high word 1: 0x10B16 = 68374 -> 6837.4 W
        f.truncate(23);
        let crc = crc16_modbus(&f);
        f.extend_from_slice(&crc.to_le_bytes());
        assert_eq!(decode_pzem(&f, 0xF8).unwrap().power_w, 6837.4);
    }

    #[test]
    fn bad_frames() {
        let mut f = sample_reply();
        f[5] ^= 1;
        assert_eq!(decode_pzem(&f, 0xF8), Err(FrameError::Crc));
        let mut e = vec![0x01, 0x84, 0x02];
        let crc = crc16_modbus(&e);
        e.extend_from_slice(&crc.to_le_bytes());
        assert_eq!(decode_pzem(&e, 0x01), Err(FrameError::Exception(2)));
        // Wrong address for a specific poll.
        assert_eq!(
            decode_pzem(&sample_reply(), 0x01),
            Err(FrameError::Malformed)
        );
    }

    #[test]
    fn poll_pzem_over_memory() {
        let mut e = vec![0xF8, 0x84, 0x01];
        let crc = crc16_modbus(&e);
        e.extend_from_slice(&crc.to_le_bytes());
        let mut bad = sample_reply();
        bad[24] ^= 0xFF;
        let mut input = sample_reply();
        input.extend_from_slice(&bad);
        input.extend_from_slice(&e);
        let mut io = Mem::new(&input);
        let mut m = Meter::new(Protocol::Pzem { address: 0xF8 });
        assert_eq!(
            m.poll_once(&mut io).unwrap(),
            Reading::Sample {
                power_w: 283.8,
                meter_time_s: None
            }
        );
        assert_eq!(m.poll_once(&mut io).unwrap(), Reading::CrcError);
        assert_eq!(m.poll_once(&mut io).unwrap(), Reading::DeviceError(1));
        assert_eq!(m.poll_once(&mut io).unwrap(), Reading::Timeout);
        assert_eq!(io.output.len(), 32);
        assert_eq!(&io.output[..8], &pzem_request(0xF8));
    }

    #[test]
    fn poll_scpi_and_csv() {
        let mut io = Mem::new(b"1.875E+02\r\nhello\n42 W\n");
        let mut m = Meter::new(Protocol::Scpi {
            query: DEFAULT_SCPI_QUERY.into(),
        });
        let s = |p| Reading::Sample {
            power_w: p,
            meter_time_s: None,
        };
        assert_eq!(m.poll_once(&mut io).unwrap(), s(187.5));
        assert_eq!(m.poll_once(&mut io).unwrap(), Reading::Garbage);
        assert_eq!(m.poll_once(&mut io).unwrap(), s(42.0));
        assert_eq!(m.poll_once(&mut io).unwrap(), Reading::Timeout);
        assert_eq!(
            io.output,
            b":MEAS:POW?\n:MEAS:POW?\n:MEAS:POW?\n:MEAS:POW?\n"
        );

        let mut io = Mem::new(b"100.5,12.25\nx,1\n101,nan\n102,13\n103,1");
        let mut m = Meter::new(Protocol::Csv);
        assert_eq!(
            m.poll_once(&mut io).unwrap(),
            Reading::Sample {
                power_w: 12.25,
                meter_time_s: Some(100.5)
            }
        );
        assert_eq!(m.poll_once(&mut io).unwrap(), Reading::Garbage);
        assert_eq!(m.poll_once(&mut io).unwrap(), Reading::Garbage);
        assert_eq!(
            m.poll_once(&mut io).unwrap(),
            Reading::Sample {
                power_w: 13.0,
                meter_time_s: Some(102.0)
            }
        );
        // An unterminated line waits for its newline.
        assert_eq!(m.poll_once(&mut io).unwrap(), Reading::Timeout);
        assert!(io.output.is_empty());
    }
}
