//! Shared helpers of the stepping tests: a G1-sized configuration, seeded
//! random numbers, states.
#![allow(dead_code)]

use nalgebra::Vector3;
use rmp_control::config::{FootConfig, StepConfig, StepParams};
use rmp_control::planner::{CentroidalState, FootState, MeasuredState};

/// A rectangular sole of the G1's size: its four sphere centres about the
/// ankle, 0.1 m ahead and behind, 0.04 m to either side.
pub fn sole() -> Vec<[f64; 2]> {
    vec![[0.12, 0.03], [-0.05, 0.03], [-0.05, -0.03], [0.12, -0.03]]
}

/// Both feet, 35 kg, a 0.7 m leg, the default parameters.
pub fn config() -> StepConfig {
    StepConfig {
        left: FootConfig {
            frame: "left_sole".into(),
            sole: sole(),
        },
        right: FootConfig {
            frame: "right_sole".into(),
            sole: sole(),
        },
        mass: 35.0,
        leg_length: 0.7,
        gravity: 9.81,
        params: StepParams::default(),
    }
}

/// xorshift64: deterministic, dependency-free.
pub struct Rng(pub u64);
impl Rng {
    /// Uniform in `[0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in `[-scale, scale)`.
    pub fn symmetric(&mut self, scale: f64) -> f64 {
        scale * (2.0 * self.uniform() - 1.0)
    }
}

/// A foot on the floor at `(x, y)` facing `yaw`.
pub fn foot(x: f64, y: f64, yaw: f64) -> FootState {
    FootState {
        position: Vector3::new(x, y, 0.0),
        yaw,
        vertical_speed: 0.0,
        contact: Some(true),
    }
}

/// Standing with the feet `width` apart, the CoM at rest between them at
/// 0.7 m, moving at `velocity`.
pub fn standing(width: f64, velocity: Vector3<f64>) -> MeasuredState {
    MeasuredState {
        centroidal: CentroidalState {
            com: Vector3::new(0.035, 0.0, 0.7),
            com_velocity: velocity,
            angular_momentum: Vector3::zeros(),
        },
        feet: [foot(0.0, 0.5 * width, 0.0), foot(0.0, -0.5 * width, 0.0)],
    }
}
