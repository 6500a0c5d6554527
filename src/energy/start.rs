//! The start sequence: in which order the bed and the hot end are brought to
//! temperature before the first layer, and how long that takes.
//!
//! Slicers write the heaters' commands around the printer's start G-code.
//! Without temperature commands in it, PrusaSlicer 2.5 writes `M190` (set the
//! bed and wait) and `M104` (set the hot end) before it and `M109` (wait for
//! the hot end) after it (GCode.cpp, `_print_first_layer_bed_temperature` and
//! `_print_first_layer_extruder_temperatures`), and CuraEngine 4.13 writes
//! `M190` then `M109`: the bed heats alone, then the hot end
//! ([`HeatOrder::BedFirst`]). A start G-code that sets a heater itself
//! (Prusa's own MK3S profile: `M104`, `M140`, `M190`, `M109`) replaces the
//! slicer's command for that heater, so the order is the start G-code's
//! ([`HeatOrder::of_start_gcode`]). Heating both at once
//! ([`HeatOrder::Together`]) saves the shorter of the two heat-ups and the
//! bed's holding power meanwhile; `morphwatt gcode --save-energy
//! heat-together` makes that change in a G-code file.

use super::printer::Machine;
use crate::error::Result;
use serde::Serialize;

/// The order in which the heaters come up before the first layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum HeatOrder {
    /// The bed is heated and waited for, then the hot end (`M190`, `M104`,
    /// `M109`): PrusaSlicer's and CuraEngine's own commands.
    BedFirst,
    /// Both are switched on, then the bed and the hot end are waited for
    /// (`M104`, `M140`, `M190`, `M109`).
    Together,
    /// The hot end is heated and waited for, then the bed (`M109`, `M190`).
    HotEndFirst,
}

impl HeatOrder {
    /// The name as the CLI and JSON write it (`bed-first`, `together`,
    /// `hot-end-first`).
    pub fn name(self) -> &'static str {
        match self {
            HeatOrder::BedFirst => "bed-first",
            HeatOrder::Together => "together",
            HeatOrder::HotEndFirst => "hot-end-first",
        }
    }

    /// The order PrusaSlicer 2.5 prints with `start_gcode` as the printer's
    /// start G-code (the module doc): a heater the start G-code does not set
    /// (no `M140`/`M190` for the bed, no `M104`/`M109` for the hot end)
    /// gets PrusaSlicer's command: the bed's `M190` before the start G-code,
    /// the hot end's `M104` before it and `M109` after it. Then the heaters
    /// switched on when the first wait (`M190` or `M109`, which also switch
    /// their heater on) comes decide: the bed alone is
    /// [`HeatOrder::BedFirst`], the hot end alone [`HeatOrder::HotEndFirst`],
    /// both (or no wait at all) [`HeatOrder::Together`]. Comments (`;` to the end of the line) are
    /// skipped, and `\n` written as two characters (as config files store
    /// it) separates lines. The start G-code's own set-points (a probing
    /// temperature, say) are not read: the print's temperatures are.
    pub fn of_start_gcode(start_gcode: &str) -> HeatOrder {
        #[derive(Clone, Copy, PartialEq)]
        enum Cmd {
            BedSet,
            BedWait,
            HotSet,
            HotWait,
        }
        let text = start_gcode.replace("\\n", "\n");
        let mut cmds: Vec<Cmd> = text
            .lines()
            .filter_map(|l| {
                let code = l.split(';').next().unwrap_or("").trim();
                let word = code.split_whitespace().next()?.to_ascii_uppercase();
                match word.as_str() {
                    "M140" => Some(Cmd::BedSet),
                    "M190" => Some(Cmd::BedWait),
                    "M104" => Some(Cmd::HotSet),
                    "M109" => Some(Cmd::HotWait),
                    _ => None,
                }
            })
            .collect();
        let sets_bed = cmds.iter().any(|c| matches!(c, Cmd::BedSet | Cmd::BedWait));
        let sets_hot = cmds.iter().any(|c| matches!(c, Cmd::HotSet | Cmd::HotWait));
        if !sets_hot {
            cmds.insert(0, Cmd::HotSet);
            cmds.push(Cmd::HotWait);
        }
        if !sets_bed {
            cmds.insert(0, Cmd::BedWait);
        }
        // The heaters on at the first wait (`M190`/`M109` also switch on).
        let (mut bed, mut hot) = (false, false);
        for c in cmds {
            match c {
                Cmd::BedSet => bed = true,
                Cmd::HotSet => hot = true,
                Cmd::BedWait => bed = true,
                Cmd::HotWait => hot = true,
            }
            if matches!(c, Cmd::BedWait | Cmd::HotWait) {
                break;
            }
        }
        match (bed, hot) {
            (true, false) => HeatOrder::BedFirst,
            (false, true) => HeatOrder::HotEndFirst,
            _ => HeatOrder::Together,
        }
    }

    /// Bring `machine`'s bed to `bed_k` and its hot end to `hot_end_k` (K;
    /// `None`: off) in this order; returns the time it took, s (the
    /// machine's clock and energy move on by it).
    ///
    /// # Errors
    /// As [`Machine::wait_bed`]: a set-point the heater cannot reach.
    pub fn heat(
        self,
        machine: &mut Machine,
        bed_k: Option<f64>,
        hot_end_k: Option<f64>,
    ) -> Result<f64> {
        let t0 = machine.time_s;
        match self {
            HeatOrder::BedFirst => {
                machine.set_bed(bed_k);
                machine.wait_bed(false)?;
                machine.set_hot_end(hot_end_k);
                machine.wait_hot_end(false)?;
            }
            HeatOrder::Together => {
                machine.set_hot_end(hot_end_k);
                machine.set_bed(bed_k);
                machine.wait_bed(false)?;
                machine.wait_hot_end(false)?;
            }
            HeatOrder::HotEndFirst => {
                machine.set_hot_end(hot_end_k);
                machine.wait_hot_end(false)?;
                machine.set_bed(bed_k);
                machine.wait_bed(false)?;
            }
        }
        Ok(machine.time_s - t0)
    }
}
