//! `rmp.control.TorqueBalanceController`: the whole torque-level balance
//! loop of `rmp_control::torque_balance` (planner, regulator, velocity
//! hierarchy, torque QP), one tick at a time.

use pyo3::prelude::*;
use rmp_control::torque_balance::{TorqueBalanceController, TorqueBalanceError, TorqueBalanceSettings, UprightTask};
use rmp_control::RegulatorGains;

use crate::control::PyDesiredMotion;
use crate::control_config::{config_to_py, PyStepConfig};
use crate::control_planner::{PyPlannerEvent, PyStepPlanner};
use crate::control_torque::{torque_to_py, PyTorqueQpParams, PyTorqueSolution, PyTorqueState};
use crate::errors::{no_panic, to_py, InputError};
use crate::model::PyModel;

/// A controller error as its Python exception: a bad configuration, setting
/// or stale state as `rmp.InputError` (naming it), rmp-core's and the QP's
/// as theirs (no QP solution at this state: `rmp.UndefinedError`).
fn balance_to_py(err: TorqueBalanceError) -> PyErr {
    match err {
        TorqueBalanceError::Config(e) => config_to_py(e),
        TorqueBalanceError::Rmp(e) => to_py(e),
        TorqueBalanceError::Qp(e) => torque_to_py(e),
        e @ (TorqueBalanceError::Setting(_) | TorqueBalanceError::StaleState { .. }) => {
            InputError::new_err(e.to_string())
        }
    }
}

/// The torque-level balance controller that steps, as in Rust
/// (``rmp_control::torque_balance::TorqueBalanceController``): each
/// :meth:`tick` runs the :class:`StepPlanner` on the measured state
/// (releasing a foot that starts a swing, holding one that lands), the
/// balance regulator (the capture point with the centroidal angular momentum,
/// ``horizon`` ahead), the velocity hierarchy, and the :class:`TorqueQp`
/// (CoM acceleration and ``dk_G/dt`` from the regulator, the swing foot's
/// path, the optional upright frame, posture toward the hierarchy's
/// velocities). Feet are the configuration's (0 left, 1 right), each sole
/// the largest rectangle centred on the foot frame inside its polygon.
///
/// Args:
///     model: the robot (floating base).
///     config: the :class:`StepConfig` (feet, soles, stepping parameters;
///         its inertia parameters set the QP's inertia task).
///     dt: the control period (s).
///     horizon: the regulator's horizon (s): the time over which the
///         desired CoM velocity and ``k_G`` are reached.
///     capture_point_gain, height_stiffness, height_damping,
///         angular_momentum_damping, hip_strategy, cop_margin: the
///         regulator's gains (as :class:`BalanceRegulator`'s).
///     qp: the :class:`TorqueQpParams` (default: ``TorqueQpParams()``).
///     friction: Coulomb friction of the soles.
///     min_normal_force: least normal force of a held sole (N).
///     swing_weight: weight of the swing foot's acceleration task.
///     stepping: ``False`` keeps both feet down (the planner is not run).
///     upright: a frame (the torso) held at its orientation of the first
///         tick, or ``None``.
///     upright_stiffness: its stiffness in units of ``omega0^2``
///         (critically damped).
///     upright_weight: the weight of its angular rows.
///
/// The velocity hierarchy runs with its defaults; :meth:`from_toml` sets
/// every setting, the hierarchy's included.
#[pyclass(module = "rmp.control", name = "TorqueBalanceController")]
pub struct PyTorqueBalanceController {
    inner: TorqueBalanceController,
}

impl PyTorqueBalanceController {
    /// The controller of `model` on `config`'s feet with `settings`.
    fn with_settings(
        model: &Bound<'_, PyModel>,
        config: &PyStepConfig,
        settings: TorqueBalanceSettings,
    ) -> PyResult<Self> {
        let model = model.get().model();
        let inner = no_panic(|| TorqueBalanceController::new(model, &config.inner, settings).map_err(balance_to_py))?;
        Ok(Self { inner })
    }
}

#[pymethods]
impl PyTorqueBalanceController {
    #[new]
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (
        model, config, *, dt = 0.001, horizon = 0.05, capture_point_gain = 3.0, height_stiffness = 100.0,
        height_damping = 20.0, angular_momentum_damping = 5.0, hip_strategy = 1.0, cop_margin = 0.05, qp = None,
        friction = 0.7, min_normal_force = 5.0, swing_weight = 100.0, stepping = true, upright = None,
        upright_stiffness = 7.0, upright_weight = 10.0
    ))]
    fn new(
        model: &Bound<'_, PyModel>,
        config: &PyStepConfig,
        dt: f64,
        horizon: f64,
        capture_point_gain: f64,
        height_stiffness: f64,
        height_damping: f64,
        angular_momentum_damping: f64,
        hip_strategy: f64,
        cop_margin: f64,
        qp: Option<&PyTorqueQpParams>,
        friction: f64,
        min_normal_force: f64,
        swing_weight: f64,
        stepping: bool,
        upright: Option<String>,
        upright_stiffness: f64,
        upright_weight: f64,
    ) -> PyResult<Self> {
        let defaults = TorqueBalanceSettings::default();
        let settings = TorqueBalanceSettings {
            dt,
            regulator: RegulatorGains {
                capture_point_gain,
                height_stiffness,
                height_damping,
                angular_momentum_damping,
                hip_strategy,
                cop_margin,
                horizon,
                ..defaults.regulator.clone()
            },
            qp: qp.map_or(defaults.qp.clone(), |p| p.inner.clone()),
            friction,
            min_normal_force,
            swing_weight,
            stepping,
            upright: upright.map(|frame| UprightTask {
                stiffness: upright_stiffness,
                weight: upright_weight,
                ..UprightTask::new(&frame)
            }),
            ..defaults
        };
        Self::with_settings(model, config, settings)
    }

    /// The controller with every setting from TOML text (the Rust
    /// ``TorqueBalanceSettings``: ``dt``, ``friction``, ... at the top, the
    /// tables ``[regulator]``, ``[hierarchy]``, ``[qp]`` and ``[upright]``;
    /// every field optional with its default, a misspelt one refused by name
    /// as ``rmp.InputError``).
    #[staticmethod]
    fn from_toml(model: &Bound<'_, PyModel>, config: &PyStepConfig, text: &str) -> PyResult<Self> {
        let settings = TorqueBalanceSettings::from_toml(text).map_err(balance_to_py)?;
        Self::with_settings(model, config, settings)
    }

    /// The settings as TOML text (``from_toml`` reads it back).
    fn settings_toml(&self) -> PyResult<String> {
        self.inner.settings().to_toml().map_err(balance_to_py)
    }

    /// One tick at ``time`` (s, after the last tick's) on the measured
    /// :class:`TorqueState` (the GIL released): the joint torques, the QP's
    /// accelerations and the soles' wrenches. ``rmp.InputError`` for a stale
    /// time or a state of the wrong length or not finite (naming it);
    /// ``rmp.UndefinedError`` when the torque QP has no solution.
    fn tick(&mut self, py: Python<'_>, time: f64, state: &PyTorqueState) -> PyResult<PyTorqueSolution> {
        let controller = &mut self.inner;
        let solution =
            py.detach(|| no_panic(|| controller.tick(time, &state.as_state()).cloned().map_err(balance_to_py)))?;
        Ok(PyTorqueSolution { inner: solution })
    }

    /// What the planner did in the last tick.
    #[getter]
    fn last_event(&self) -> PyPlannerEvent {
        PyPlannerEvent {
            inner: self.inner.last_event(),
        }
    }

    /// The last tick's desired motion: the regulator's (CoM, its velocity and
    /// ``k_G`` one ``horizon`` ahead, the nominal CRB inertia).
    #[getter]
    fn desired(&self) -> PyDesiredMotion {
        PyDesiredMotion {
            inner: *self.inner.desired(),
        }
    }

    /// A copy of the step planner (its swing in progress, the steps taken).
    #[getter]
    fn planner(&self) -> PyStepPlanner {
        PyStepPlanner {
            inner: self.inner.planner().clone(),
        }
    }

    /// Whether each foot (0 left, 1 right) is held.
    #[getter]
    fn contact_active(&self) -> Vec<bool> {
        self.inner.hierarchy().contact_active().to_vec()
    }

    /// The control period (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.settings().dt
    }

    fn __repr__(&self) -> String {
        let s = self.inner.settings();
        format!(
            "rmp.control.TorqueBalanceController(dt={}, stepping={}, upright={:?})",
            s.dt,
            if s.stepping { "True" } else { "False" },
            s.upright.as_ref().map(|u| u.frame.as_str())
        )
    }
}
