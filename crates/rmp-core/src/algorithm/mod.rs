//! The algorithms, one per file. Each has the shape
//! `fn algo(model, workspace, inputs) -> Result<&output>`: inputs are checked
//! up front, results live in the [`Workspace`](crate::Workspace).

pub mod bias_forces;
pub mod centroidal_momentum;
pub mod cop;
pub mod crb_inertia;
pub mod crb_inertia_jacobian;
pub mod ellipsoid;
pub mod jacobian;
pub mod kinematics;
pub mod mass_matrix;
pub mod momentum;
pub mod rmp_state;
pub mod shaping;

pub use bias_forces::{bias_forces, frame_acceleration_from_dynamics, inverse_dynamics};
pub use centroidal_momentum::{centroidal_momentum, centroidal_momentum_rate};
pub use cop::{center_of_pressure, ContactWrench, Ground};
pub use crb_inertia::{
    center_of_mass, center_of_mass_from_kinematics, crb_inertia, crb_inertia_from_kinematics, InertiaFrame,
};
pub use ellipsoid::{equimomental_ellipsoid, equimomental_ellipsoid_from_kinematics, Ellipsoid};
pub use jacobian::{com_jacobian, com_jacobian_from_kinematics, frame_jacobian, frame_jacobian_from_kinematics};
pub use kinematics::{forward_kinematics, frame_pose};
pub use mass_matrix::mass_matrix;
pub use momentum::{
    centroidal_momentum_matrix, centroidal_momentum_matrix_from_kinematics, mechanical_connection, spatial_momentum,
};
pub use rmp_state::{rmp_sample, rmp_state, rmp_state_with_velocity, RmpSample, RmpState};
