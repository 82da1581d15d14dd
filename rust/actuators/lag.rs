//! First-order actuator dynamics: `T u_dot = u_command - u`, discretized exactly for a
//! command held over the step, `u_k = u_{k-1} + (1 - exp(-dt / T)) (u_command,k - u_{k-1})`,
//! then clipped to the limits. `u_k` is the force the actuator delivers over step k; with
//! `T = 0` it is the command itself.
use crate::model::Model;

#[derive(Clone, Debug)]
pub struct ActuatorLag {
    /// Per actuator `1 - exp(-dt / T)` (1 where `T = 0`).
    pub gain: Vec<f64>,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    /// The delivered `u` (n_actuators).
    pub u: Vec<f64>,
}

impl ActuatorLag {
    pub fn new(model: &Model, dt: f64) -> ActuatorLag {
        let gain = model
            .actuator_time_constant
            .iter()
            .map(|&T| if T > 0.0 { -(-dt / T).exp_m1() } else { 1.0 })
            .collect();
        let mut lag = ActuatorLag {
            gain,
            lower: model.actuator_lower.clone(),
            upper: model.actuator_upper.clone(),
            u: vec![0.0; model.n_actuators()],
        };
        lag.reset();
        lag
    }

    /// At rest: `u = 0`, clipped into the limits.
    pub fn reset(&mut self) {
        for j in 0..self.u.len() {
            self.u[j] = 0.0f64.max(self.lower[j]).min(self.upper[j]);
        }
    }

    /// One step toward `command`.
    pub fn update(&mut self, command: &[f64]) {
        debug_assert_eq!(command.len(), self.u.len(), "ActuatorLag::update: one command per actuator");
        for j in 0..self.u.len() {
            let u = if self.gain[j] == 1.0 {
                command[j]
            } else {
                self.u[j] + self.gain[j] * (command[j] - self.u[j])
            };
            self.u[j] = u.max(self.lower[j]).min(self.upper[j]);
        }
    }
}

/// What the controller sends to the lagged actuators, given the allocation `u`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CommandStage {
    /// Command the allocation itself (held over the step); the lag delivers it late.
    Hold,
    /// Invert the lag's exact discrete model: command `c = u_est + (u - u_est) / gain`, clipped
    /// to the limits, so that the delivered thrust reaches `u` in one step where the limits
    /// allow (`u_est` is the controller's copy of the lag state).
    LagInverse,
    /// As `LagInverse`, and allocate within the thrust the lag can deliver this step,
    /// `[u_est + gain (lower - u_est), u_est + gain (upper - u_est)]`, so that the allocation
    /// itself resolves the rate limit (in priority order with `priority = "tasks"`).
    LagAllocate,
}

impl std::str::FromStr for CommandStage {
    type Err = crate::error::Error;
    fn from_str(s: &str) -> crate::error::Result<CommandStage> {
        match s {
            "hold" => Ok(CommandStage::Hold),
            "lag_inverse" => Ok(CommandStage::LagInverse),
            "lag_allocate" => Ok(CommandStage::LagAllocate),
            other => Err(crate::error::Error::Input(format!(
                "command_stage: expected \"hold\", \"lag_inverse\" or \"lag_allocate\", got {other:?}"
            ))),
        }
    }
}

impl CommandStage {
    pub fn name(self) -> &'static str {
        match self {
            CommandStage::Hold => "hold",
            CommandStage::LagInverse => "lag_inverse",
            CommandStage::LagAllocate => "lag_allocate",
        }
    }
}
