//! Measured print energy (paper Eq 29): a live power meter on a serial port,
//! its append-only log, and the energy of a log by the trapezoidal rule.
//!
//! * [`frames`]: the meters' protocols byte for byte (PZEM-004T over
//!   Modbus-RTU with its CRC-16, SCPI power analysers, streamed
//!   `timestamp,watts` lines) and one poll over any `Read + Write`.
//! * [`port`]: the serial port and the logging loop ([`Logger`]): timeouts,
//!   gaps, reconnection with exponential back-off, the stop flag.
//! * [`log`]: the `time_s,power_w,event` CSV file ([`CsvLog`]) and reading
//!   it back ([`PowerLog`]), with the layer start times.
//! * [`integrate`](mod@integrate): E = sum of the trapezoids of P dt (Eq
//!   29), gaps left out and reported, and per-window (per-layer) energy.
//!
//! Powers are W at the wall, times s, energies J.

pub mod frames;
pub mod integrate;
pub mod log;
pub mod port;

pub use frames::{
    crc16_modbus, decode_pzem, parse_scpi_power, parse_stream_line, pzem_request, FrameError,
    Meter, Protocol, PzemReading, Reading, DEFAULT_SCPI_QUERY, MAX_LINE_BYTES,
    PZEM_GENERAL_ADDRESS,
};
pub use integrate::{integrate, windows, Gap, Integral, LayerEnergy, Options, DEFAULT_GAP_FACTOR};
pub use log::{read_layer_times, CsvLog, PowerLog, LOG_HEADER};
pub use port::{open_port, Counters, Logger, MeterOptions};
