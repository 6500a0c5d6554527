//! The pipeline between the two halves of the estimate: the reading side
//! (parse, interpret, batch) sends [`Op`]s over a bounded channel to the
//! planning thread, which plans every move ([`super::planner`]), times it and
//! runs the time, the extrusion (Eq 27 at the nozzle set-point) and the
//! state changes through the printer's power model ([`Machine`], Eq 28's
//! time feeding the per-line energy of [`Breakdown`]).
//!
//! Memory stays constant: batches of [`BATCH`] ops, at most [`IN_FLIGHT`] of
//! them in flight, emptied batches sent back for reuse; one entry per layer.

use super::planner::{Junction, Limits, Planner, Sink};
use super::{GcodeLayer, HOME_TIME_S};
use crate::energy::material::Material;
use crate::energy::printer::{Machine, Printer};
use crate::energy::Breakdown;
use crate::error::{Error, Location, Result};

/// State changes waiting for the next move (or a flush): applied just
/// before that move's time runs, so the energy sees them in file order.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Events {
    /// A new hot-end set-point, K (`Some(None)`: off).
    pub hot_end: Option<Option<f64>>,
    /// A new bed set-point, K (`Some(None)`: off).
    pub bed: Option<Option<f64>>,
    /// A new part-fan duty in [0, 1].
    pub fan: Option<f64>,
    /// A layer starts here; its z when the slicer said it (NaN otherwise).
    pub layer: Option<f64>,
    /// The 1-based line where that layer starts (its marker comment, or
    /// the move that started it).
    pub layer_line: usize,
}

impl Events {
    /// Whether anything changes.
    pub fn any(&self) -> bool {
        self.hot_end.is_some() || self.bed.is_some() || self.fan.is_some() || self.layer.is_some()
    }
}

/// What each planned move carries to the accounting (small: events are
/// rare and boxed).
#[derive(Debug, Default)]
pub(super) struct Payload {
    /// Filament this move pushes (net positive extrusion), mm.
    pub filament_mm: f64,
    /// Z at the move's end, mm.
    pub z: f64,
    /// State changes applied just before the move.
    pub events: Option<Box<Events>>,
}

/// The energy and layer side: consumes finished moves in order.
pub(super) struct Account<'a> {
    /// The power model, run forward in time.
    pub machine: Machine<'a>,
    material: &'a Material,
    /// Filament cross-section, mm^2.
    pub area_mm2: f64,
    run_s: f64,
    volume_batch: f64,
    /// Filament pushed so far, mm.
    pub filament_mm: f64,
    /// Moves planned so far.
    pub moves: u64,
    /// The layers so far (the last one still open).
    pub layers: Vec<GcodeLayer>,
    layer_start: Option<(Breakdown, f64, f64)>,
    layer_z_known: bool,
}

impl<'a> Account<'a> {
    /// A cold `printer` in `ambient_k`, extruding `material` of
    /// `diameter_mm`; nothing run yet.
    pub fn new(
        printer: &'a Printer,
        ambient_k: f64,
        material: &'a Material,
        diameter_mm: f64,
    ) -> Self {
        Account {
            machine: Machine::new(printer, ambient_k),
            material,
            area_mm2: std::f64::consts::PI * diameter_mm * diameter_mm / 4.0,
            run_s: 0.0,
            volume_batch: 0.0,
            filament_mm: 0.0,
            moves: 0,
            layers: Vec::new(),
            layer_start: None,
            layer_z_known: true,
        }
    }

    /// Run the batched move time and extrusion through the machine.
    fn settle(&mut self) {
        if self.run_s > 0.0 {
            self.machine.run(self.run_s, true);
            self.run_s = 0.0;
        }
        if self.volume_batch > 0.0 {
            self.machine.extrude(self.material, self.volume_batch);
            self.volume_batch = 0.0;
        }
    }

    /// Close the last layer: its time, filament and energy so far.
    pub fn close_layer(&mut self) {
        if let (Some((e0, t0, f0)), Some(l)) = (self.layer_start, self.layers.last_mut()) {
            l.time_s = self.machine.time_s - t0;
            l.filament_mm = self.filament_mm - f0;
            l.energy = self.machine.energy.since(&e0);
        }
    }

    /// Apply state changes (settling what ran before them first).
    fn apply(&mut self, ev: &Events) {
        if !ev.any() {
            return;
        }
        self.settle();
        if let Some(h) = ev.hot_end {
            self.machine.set_hot_end(h);
        }
        if let Some(b) = ev.bed {
            self.machine.set_bed(b);
        }
        if let Some(f) = ev.fan {
            self.machine.set_fan(f);
        }
        if let Some(z) = ev.layer {
            self.close_layer();
            self.layers.push(GcodeLayer {
                index: self.layers.len(),
                line: ev.layer_line,
                z,
                time_s: 0.0,
                filament_mm: 0.0,
                nozzle_temp_k: self
                    .machine
                    .hot_end
                    .set_k
                    .unwrap_or(self.machine.ambient_k()),
                energy: Breakdown::default(),
            });
            self.layer_start = Some((self.machine.energy, self.machine.time_s, self.filament_mm));
            self.layer_z_known = z.is_finite();
        }
    }

    /// Apply `events` with the planner empty (a synchronising command: the
    /// head is at rest).
    fn sync(&mut self, planner: &mut Planner<Payload>, events: &Events) {
        planner.flush(self);
        self.apply(events);
        self.settle();
    }
}

/// What the head does after a synchronising command.
#[derive(Debug, Clone, Copy)]
pub(super) enum After {
    Nothing,
    Dwell(f64),
    Home,
    WaitHotEnd(bool),
    WaitBed(bool),
    MotorsOff,
}

/// One instruction from the reading thread to the planning thread.
#[derive(Debug)]
pub(super) enum Op {
    Move {
        delta: [f64; 4],
        feed: f64,
        payload: Payload,
    },
    Limits(Box<Limits>),
    Junction(Junction),
    Sync {
        events: Box<Events>,
        after: After,
        line: usize,
    },
}

/// Ops per batch handed between the threads.
const BATCH: usize = 4096;
/// Batches in flight (bounded: memory stays constant).
const IN_FLIGHT: usize = 4;

/// The reading side's end of the pipeline.
pub(super) struct Pipe {
    batch: Vec<Op>,
    tx: std::sync::mpsc::SyncSender<Vec<Op>>,
    back: std::sync::mpsc::Receiver<Vec<Op>>,
    /// The planning side has stopped (on an error): stop reading.
    pub closed: bool,
}

/// The planning side's ends of the pipeline: batches in, emptied batches
/// back.
pub(super) struct PlanEnds {
    rx: std::sync::mpsc::Receiver<Vec<Op>>,
    back: std::sync::mpsc::SyncSender<Vec<Op>>,
}

impl Pipe {
    /// A new pipeline: the reading end and the planning ends.
    pub fn new() -> (Pipe, PlanEnds) {
        let (tx, rx) = std::sync::mpsc::sync_channel::<Vec<Op>>(IN_FLIGHT);
        let (back_tx, back_rx) = std::sync::mpsc::sync_channel::<Vec<Op>>(IN_FLIGHT + 2);
        let pipe = Pipe {
            batch: Vec::with_capacity(BATCH),
            tx,
            back: back_rx,
            closed: false,
        };
        (pipe, PlanEnds { rx, back: back_tx })
    }

    /// Queue `op`; a full batch goes to the planning thread.
    #[inline]
    pub fn send(&mut self, op: Op) {
        self.batch.push(op);
        if self.batch.len() >= BATCH {
            self.flush();
        }
    }

    /// Hand the current batch to the planning thread.
    pub fn flush(&mut self) {
        if self.batch.is_empty() {
            return;
        }
        let fresh = self
            .back
            .try_recv()
            .unwrap_or_else(|_| Vec::with_capacity(BATCH));
        let full = std::mem::replace(&mut self.batch, fresh);
        if self.tx.send(full).is_err() {
            self.closed = true; // the planning side stopped on an error
        }
    }

    /// A synchronising command at `line`: the pending `events` (taken),
    /// then `after`.
    pub fn sync(&mut self, events: &mut Events, after: After, line: usize) {
        self.send(Op::Sync {
            events: Box::new(std::mem::take(events)),
            after,
            line,
        });
    }
}

/// The planning thread: plan, time and account every op in order. A heater
/// wait that never ends is an [`Error::Parse`] naming its line.
pub(super) fn plan_thread<'a>(
    ends: PlanEnds,
    mut acc: Account<'a>,
    mut planner: Planner<Payload>,
    mut limits: Limits,
    source_name: &str,
) -> Result<(Account<'a>, Junction)> {
    let PlanEnds { rx, back } = ends;
    while let Ok(mut batch) = rx.recv() {
        for op in batch.drain(..) {
            match op {
                Op::Move {
                    delta,
                    feed,
                    payload,
                } => {
                    if let Some(p) = planner.push(delta, feed, &limits, payload, &mut acc) {
                        if let Some(ev) = p.events {
                            acc.apply(&ev);
                        }
                    }
                }
                Op::Limits(l) => limits = *l,
                Op::Junction(j) => planner.junction = j,
                Op::Sync {
                    events,
                    after,
                    line,
                } => {
                    acc.sync(&mut planner, &events);
                    let m = &mut acc.machine;
                    let waited = match after {
                        After::Nothing => Ok(0.0),
                        After::Dwell(t) => {
                            m.run(t, false);
                            Ok(0.0)
                        }
                        After::Home => {
                            m.run(HOME_TIME_S, true);
                            Ok(0.0)
                        }
                        After::WaitHotEnd(both) => m.wait_hot_end(both).map_err(|e| ("M109", e)),
                        After::WaitBed(both) => m.wait_bed(both).map_err(|e| ("M190", e)),
                        After::MotorsOff => {
                            m.set_motors(false);
                            Ok(0.0)
                        }
                    };
                    if let Err((cmd, e)) = waited {
                        return Err(Error::parse(
                            source_name,
                            Location::Line(line),
                            format!("{cmd}: {e}"),
                        ));
                    }
                }
            }
        }
        let _ = back.try_send(batch);
    }
    Ok((acc, planner.junction))
}

impl Sink<Payload> for Account<'_> {
    fn block(&mut self, t: f64, p: Payload) {
        if let Some(ev) = &p.events {
            self.apply(ev);
        }
        self.moves += 1;
        // The limits keep t finite; never let a stray NaN stop the clock.
        if t.is_finite() {
            self.run_s += t.max(0.0);
        }
        if p.filament_mm > 0.0 {
            self.filament_mm += p.filament_mm;
            self.volume_batch += p.filament_mm * self.area_mm2;
            if !self.layer_z_known {
                if let Some(l) = self.layers.last_mut() {
                    l.z = p.z;
                    self.layer_z_known = true;
                }
            }
        }
    }
}
