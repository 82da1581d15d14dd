//! Thruster faults: from time `t` on, a thruster is dead (its limits become 0), stuck (it
//! delivers `value` whatever it is commanded) or weak (its limits are scaled by `value`).
//! A fault acts on the plant's actuator limits (the lag's clip) and, if the allocator is told,
//! on the bounds the allocator solves within.
use crate::error::{Error, Result};
use crate::model::Model;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaultKind {
    /// Limits 0 from `t`: the thruster delivers nothing.
    Dead,
    /// Delivers `value` (N) from `t`, whatever it is commanded.
    Stuck,
    /// Limits scaled by `value` (in [0, 1]) from `t`.
    Weak,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThrusterFault {
    /// Index among the model's thrusters (its first actuators).
    pub thruster: usize,
    /// From this time on (s).
    pub t: f64,
    pub kind: FaultKind,
    /// Stuck: the thrust held (N, within the nominal limits); weak: the scale; dead: unused.
    pub value: f64,
}

impl ThrusterFault {
    /// Checks the fault against `model`; `what` names it in errors.
    pub fn check(&self, model: &Model, what: &str) -> Result<()> {
        let n = model.thrusters.len();
        if self.thruster >= n {
            return Err(Error::Input(format!(
                "{what}.thruster: {} is not a thruster index (the model has {n})",
                self.thruster
            )));
        }
        if !self.t.is_finite() || self.t < 0.0 {
            return Err(Error::Input(format!("{what}.t: expected a finite time >= 0 s, got {}", self.t)));
        }
        let (lo, hi) = (model.actuator_lower[self.thruster], model.actuator_upper[self.thruster]);
        match self.kind {
            FaultKind::Dead => {}
            FaultKind::Stuck => {
                if !(self.value >= lo && self.value <= hi) {
                    return Err(Error::Input(format!(
                        "{what}.value: a stuck thrust must lie within the limits [{lo}, {hi}], got {}",
                        self.value
                    )));
                }
            }
            FaultKind::Weak => {
                if !(self.value >= 0.0 && self.value <= 1.0) {
                    return Err(Error::Input(format!(
                        "{what}.value: a weak thruster's scale must lie in [0, 1], got {}",
                        self.value
                    )));
                }
            }
        }
        Ok(())
    }

    /// The limits of the thruster under this fault, from its nominal `(lo, hi)`.
    pub fn limits(&self, lo: f64, hi: f64) -> (f64, f64) {
        match self.kind {
            FaultKind::Dead => (0.0f64.max(lo).min(hi), 0.0f64.max(lo).min(hi)),
            FaultKind::Stuck => (self.value, self.value),
            FaultKind::Weak => (lo * self.value, hi * self.value),
        }
    }
}

/// Applies every fault whose time has come to `lower`, `upper` (from the nominal limits
/// `lower0`, `upper0`; later faults of one thruster override earlier ones). Returns true if
/// the limits changed at this call. `active[i]` records that fault `i` has been applied.
#[allow(clippy::too_many_arguments)]
pub fn apply_faults(
    faults: &[ThrusterFault],
    active: &mut [bool],
    t: f64,
    dt: f64,
    lower0: &[f64],
    upper0: &[f64],
    lower: &mut [f64],
    upper: &mut [f64],
) -> bool {
    let mut changed = false;
    for (i, f) in faults.iter().enumerate() {
        // A fault at t acts from the first step that starts at or after t (to round-off).
        if !active[i] && t >= f.t - 1e-9 * dt {
            active[i] = true;
            changed = true;
        }
    }
    if changed {
        lower.copy_from_slice(lower0);
        upper.copy_from_slice(upper0);
        for (i, f) in faults.iter().enumerate() {
            if active[i] {
                let j = f.thruster;
                let (lo, hi) = f.limits(lower0[j], upper0[j]);
                lower[j] = lo;
                upper[j] = hi;
            }
        }
    }
    changed
}
