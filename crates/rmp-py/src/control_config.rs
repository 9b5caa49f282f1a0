//! `rmp.control.StepConfig`, `FootConfig`, `StepParams`, `StepLimits`: the
//! stepping configuration of `rmp_control::config`.

use numpy::PyArray2;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rmp_control::config::{ConfigError, FootConfig, StepConfig, StepLimits, StepParams};

use crate::convert::{points2, pose, reshape2, vector};
use crate::errors::{no_panic, InputError};
use crate::model::PyModel;

/// A configuration error as `rmp.InputError`: every variant names the
/// parameter, the frame or the sole (a frame the model lacks is an input
/// error, as for every rmp function taking a frame name).
pub fn config_to_py(err: ConfigError) -> PyErr {
    InputError::new_err(err.to_string())
}

/// One foot: its frame and its sole polygon.
///
/// Args:
///     frame: the foot frame's name in the model (its origin is the point the
///         planner places; x forward, y left, z up when standing).
///     sole: the sole's contact polygon in the frame's xy plane (m), shape
///         ``(n, 2)``, convex, 3 to 16 vertices (checked by :class:`StepConfig`).
#[pyclass(module = "rmp.control", name = "FootConfig", frozen, eq)]
#[derive(PartialEq)]
pub struct PyFootConfig {
    pub inner: FootConfig,
}

#[pymethods]
impl PyFootConfig {
    #[new]
    fn new(frame: String, sole: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(Self {
            inner: FootConfig {
                frame,
                sole: points2(sole, "sole")?,
            },
        })
    }

    /// The foot frame's name.
    #[getter]
    fn frame(&self) -> String {
        self.inner.frame.clone()
    }

    /// The sole polygon (m, in the foot frame), shape ``(n, 2)``.
    #[getter]
    fn sole<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let flat = self.inner.sole.iter().flatten().copied().collect();
        reshape2(py, flat, self.inner.sole.len(), 2)
    }

    fn __repr__(&self) -> String {
        format!(
            "rmp.control.FootConfig(frame={:?}, sole={:?})",
            self.inner.frame, self.inner.sole
        )
    }
}

/// Defines the Python class of a struct of `f64` fields: a getter per field,
/// `as_dict()`, and (for parameters) a keyword constructor over the Rust
/// defaults that names an unknown keyword.
macro_rules! float_fields {
    ($py:ident, $rust:ty, [$($field:ident),+ $(,)?] $($extra:tt)*) => {
        impl $py {
            /// The field names, in the Rust struct's order.
            const FIELDS: &'static [&'static str] = &[$(stringify!($field)),+];

            fn set(inner: &mut $rust, name: &str, value: f64) -> PyResult<()> {
                match name {
                    $(stringify!($field) => inner.$field = value,)+
                    _ => {
                        return Err(InputError::new_err(format!(
                            "unknown parameter `{name}`; the parameters are {}",
                            Self::FIELDS.join(", ")
                        )))
                    }
                }
                Ok(())
            }

            fn values(&self) -> Vec<(&'static str, f64)> {
                vec![$((stringify!($field), self.inner.$field)),+]
            }
        }

        #[pymethods]
        impl $py {
            $($extra)*

            $(
                #[doc = concat!("The `", stringify!($field), "` field (its unit in the class doc).")]
                #[getter]
                fn $field(&self) -> f64 {
                    self.inner.$field
                }
            )+

            /// A copy with the keywords changed (an unknown one is an ``InputError``).
            #[pyo3(signature = (**fields))]
            fn replace(&self, fields: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
                let mut inner = self.inner.clone();
                for (k, v) in fields.into_iter().flat_map(|d| d.iter()) {
                    let name: String = k.extract()?;
                    let value: f64 = v
                        .extract()
                        .map_err(|_| InputError::new_err(format!("`{name}` must be a number")))?;
                    Self::set(&mut inner, &name, value)?;
                }
                Ok(Self { inner })
            }

            /// The fields as a dict (name: value).
            fn as_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
                let d = PyDict::new(py);
                for (k, v) in self.values() {
                    d.set_item(k, v)?;
                }
                Ok(d)
            }

            fn __repr__(&self) -> String {
                let body: Vec<String> = self.values().iter().map(|(k, v)| format!("{k}={v}")).collect();
                format!("rmp.control.{}({})", stringify!($rust), body.join(", "))
            }

            fn __eq__(&self, other: &Self) -> bool {
                self.inner == other.inner
            }
        }
    };
}

/// The dimensionless stepping parameters: lengths in leg lengths ``l``,
/// times in ``1/omega0`` (``omega0 = sqrt(g / l)``), speeds in
/// ``sqrt(g l)``, rates in ``omega0``, stiffnesses in ``omega0^2``. The
/// defaults are the values tuned on the Unitree G1; keywords override them
/// (an unknown keyword is an ``InputError``). Checked by :class:`StepConfig`.
/// Each field's meaning is in rmp-control's ``StepParams`` docs.
#[pyclass(module = "rmp.control", name = "StepParams", frozen)]
#[derive(Clone)]
pub struct PyStepParams {
    pub inner: StepParams,
}

float_fields!(
    PyStepParams,
    StepParams,
    [first_trigger,
    next_trigger,
    dwell,
    side_step,
    swing_time,
    swing_height,
    swing_drop,
    step_margin,
    min_width,
    max_width,
    max_reach,
    sink,
    spin_capture,
    close_width,
    close_reach,
    close_to,
    close_shift,
    touchdown_speed,
    min_swing_fraction,
    replan_fraction,
    touchdown_height,
    touchdown_rest_speed,
    swing_feedback,
    swing_kp,
    swing_kd,
    inertia_weight,
    inertia_stiffness,
    inertia_damping,
]

    #[new]
    #[pyo3(signature = (**params))]
    fn new(params: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Self {
            inner: StepParams::default(),
        }
        .replace(params)
    }
);

/// The stepping parameters in SI units (:meth:`StepConfig.resolve`): each
/// field is the :class:`StepParams` field of the same name times its unit,
/// plus ``omega0`` (1/s), ``mass`` (kg) and ``leg_length`` (m).
#[pyclass(module = "rmp.control", name = "StepLimits", frozen)]
#[derive(Clone)]
pub struct PyStepLimits {
    pub inner: StepLimits,
}

float_fields!(
    PyStepLimits,
    StepLimits,
    [
        omega0,
        mass,
        leg_length,
        first_trigger,
        next_trigger,
        dwell,
        side_step,
        swing_time,
        swing_height,
        swing_drop,
        step_margin,
        min_width,
        max_width,
        max_reach,
        sink,
        spin_capture,
        close_width,
        close_reach,
        close_to,
        close_shift,
        touchdown_speed,
        min_swing_fraction,
        replan_fraction,
        touchdown_height,
        touchdown_rest_speed,
        swing_feedback,
        swing_kp,
        swing_kd,
        inertia_weight,
        inertia_stiffness,
        inertia_damping,
    ]
);

/// The stepping configuration: the robot's feet, mass and leg length
/// ``l`` (the standing CoM height above the soles), gravity and the
/// dimensionless :class:`StepParams`. Validated on construction
/// (``rmp.InputError`` naming the parameter or sole); TOML in and out.
///
/// Args:
///     left: the left foot (index 0).
///     right: the right foot (index 1).
///     mass: the robot's mass (kg).
///     leg_length: ``l`` (m).
///     gravity: ``g`` (m/s^2).
///     params: the dimensionless parameters (default: ``StepParams()``).
#[pyclass(module = "rmp.control", name = "StepConfig", frozen, eq)]
#[derive(PartialEq)]
pub struct PyStepConfig {
    pub inner: StepConfig,
}

fn checked(config: StepConfig) -> PyResult<PyStepConfig> {
    config.resolve().map_err(config_to_py)?;
    Ok(PyStepConfig { inner: config })
}

#[pymethods]
impl PyStepConfig {
    #[new]
    #[pyo3(signature = (left, right, mass, leg_length, gravity = rmp_control::config::STANDARD_GRAVITY, params = None))]
    fn new(
        left: &PyFootConfig,
        right: &PyFootConfig,
        mass: f64,
        leg_length: f64,
        gravity: f64,
        params: Option<&PyStepParams>,
    ) -> PyResult<Self> {
        checked(StepConfig {
            left: left.inner.clone(),
            right: right.inner.clone(),
            mass,
            leg_length,
            gravity,
            params: params.map(|p| p.inner.clone()).unwrap_or_default(),
        })
    }

    /// The configuration of ``model`` standing at ``q`` (base pose ``base``,
    /// 4x4): its mass, the leg length as the CoM's height above the lower
    /// foot frame; the feet's frames checked (``rmp.InputError`` for a frame
    /// the model lacks).
    #[staticmethod]
    #[pyo3(signature = (model, q, base, left, right, params = None))]
    fn from_model(
        model: &Bound<'_, PyModel>,
        q: &Bound<'_, PyAny>,
        base: &Bound<'_, PyAny>,
        left: &PyFootConfig,
        right: &PyFootConfig,
        params: Option<&PyStepParams>,
    ) -> PyResult<Self> {
        let model = model.get().model();
        let q = vector(q, "q", model.nq())?;
        let base = pose(base, "base")?;
        let params = params.map(|p| p.inner.clone()).unwrap_or_default();
        let inner = no_panic(|| {
            StepConfig::from_model(model, &q, &base, left.inner.clone(), right.inner.clone(), params)
                .map_err(config_to_py)
        })?;
        Ok(Self { inner })
    }

    /// Reads and validates a TOML configuration.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        Ok(Self {
            inner: no_panic(|| StepConfig::from_toml(text).map_err(config_to_py))?,
        })
    }

    /// The configuration as TOML text.
    fn to_toml(&self) -> PyResult<String> {
        self.inner.to_toml().map_err(config_to_py)
    }

    /// The parameters in SI units.
    fn resolve(&self) -> PyResult<PyStepLimits> {
        Ok(PyStepLimits {
            inner: self.inner.resolve().map_err(config_to_py)?,
        })
    }

    /// Checks that ``model`` has both feet's frames (``rmp.InputError`` if not).
    fn check_frames(&self, model: &Bound<'_, PyModel>) -> PyResult<()> {
        self.inner.check_frames(model.get().model()).map_err(config_to_py)
    }

    /// The left foot.
    #[getter]
    fn left(&self) -> PyFootConfig {
        PyFootConfig {
            inner: self.inner.left.clone(),
        }
    }

    /// The right foot.
    #[getter]
    fn right(&self) -> PyFootConfig {
        PyFootConfig {
            inner: self.inner.right.clone(),
        }
    }

    /// The robot's mass (kg).
    #[getter]
    fn mass(&self) -> f64 {
        self.inner.mass
    }

    /// The leg length ``l`` (m).
    #[getter]
    fn leg_length(&self) -> f64 {
        self.inner.leg_length
    }

    /// Gravity ``g`` (m/s^2).
    #[getter]
    fn gravity(&self) -> f64 {
        self.inner.gravity
    }

    /// The dimensionless parameters.
    #[getter]
    fn params(&self) -> PyStepParams {
        PyStepParams {
            inner: self.inner.params.clone(),
        }
    }

    fn __repr__(&self) -> String {
        format!(
            "rmp.control.StepConfig(left={:?}, right={:?}, mass={}, leg_length={}, gravity={})",
            self.inner.left.frame, self.inner.right.frame, self.inner.mass, self.inner.leg_length, self.inner.gravity
        )
    }
}
