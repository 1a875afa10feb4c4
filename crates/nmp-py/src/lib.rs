//! `nmp._nmp`: the compiled core of the `nmp` Python package.
//!
//! Every function calls the library (`nmp::plants`, `nmp::ff`, `nmp::sim`, `nmp::study`) the
//! way the CLI does and renders its results as Python objects: numpy arrays for signals, and
//! the records of [`nmp::study::contract`] (the CLI's `--json`) as dicts and lists with the
//! same keys. The bindings hold no logic of their own.
//!
//! Errors: the library's verdicts on the input raise `ValueError` with the library's message
//! (the line the CLI prints after `nmp: `), infeasible constraints `nmp.InfeasibleError` (a
//! `ValueError`), internal failures and panics `RuntimeError`; no panic reaches the
//! interpreter. The GIL is released while the library computes; `compare`, `advise` and
//! `sweep` run in a worker thread and give way to Ctrl-C (`KeyboardInterrupt`; the worker
//! finishes its computation in the background and its result is dropped).

use nmp::control::{DEFAULT_PHASE_MARGIN_DEG, PidDesign, design_pid};
use nmp::ff::{FfError, Method, Problem, design as ff_design};
use nmp::sim::{ErrorMode, SimOptions, metrics, simulate as sim_run};
use nmp::study::contract::{self, Limits};
use nmp::traj::PiecewisePolynomial;
use num_complex::Complex64;
use numpy::PyArray1;
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde_json::Value;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::Duration;

create_exception!(
    _nmp,
    InfeasibleError,
    PyValueError,
    "No input meets the constraints (bounds on the input, output or error, or the preactuation budget)."
);

/// The default sampling period \[s\] (the CLI's `--ts`).
const DEFAULT_TS: f64 = 400e-6;

// ---------------------------------------------------------------------------------------------
// errors and the GIL

/// The Python exception of a library error.
fn py_err(e: nmp::Error) -> PyErr {
    match &e {
        nmp::Error::Ff(FfError::Infeasible(_)) => InfeasibleError::new_err(e.to_string()),
        _ if e.is_internal() => PyRuntimeError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// The exception of a caught panic.
fn panic_err(payload: Box<dyn std::any::Any + Send>) -> PyErr {
    let msg = payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into());
    PyRuntimeError::new_err(format!("internal error: {msg}"))
}

/// Runs `f` without the GIL; its errors become exceptions and a panic a `RuntimeError`.
fn detached<T: Send>(
    py: Python<'_>,
    f: impl FnOnce() -> Result<T, nmp::Error> + Send,
) -> PyResult<T> {
    match py.allow_threads(|| catch_unwind(AssertUnwindSafe(f))) {
        Ok(r) => r.map_err(py_err),
        Err(p) => Err(panic_err(p)),
    }
}

/// Runs `f` in a worker thread without the GIL, checking for signals (Ctrl-C) every 50 ms.
fn interruptible<T: Send + 'static>(
    py: Python<'_>,
    f: impl FnOnce() -> Result<T, nmp::Error> + Send + 'static,
) -> PyResult<T> {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::Builder::new()
        .name("nmp-study".into())
        .spawn(move || {
            let _ = tx.send(catch_unwind(AssertUnwindSafe(f)));
        })
        .map_err(|e| PyRuntimeError::new_err(format!("cannot start a worker thread: {e}")))?;
    let mut rx = rx;
    loop {
        // the receiver moves into the GIL-free closure and back (it is Send, not Sync)
        let (got, back) = py.allow_threads(move || {
            let got = rx.recv_timeout(Duration::from_millis(50));
            (got, rx)
        });
        rx = back;
        match got {
            Ok(Ok(r)) => return r.map_err(py_err),
            Ok(Err(p)) => return Err(panic_err(p)),
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => py.check_signals()?,
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                return Err(PyRuntimeError::new_err(
                    "internal error: the worker thread ended without a result",
                ));
            }
        }
    }
}

/// A bad-input error with the message `m`.
fn bad(m: impl Into<String>) -> nmp::Error {
    nmp::Error::Ff(FfError::InvalidArgument(m.into()))
}

// ---------------------------------------------------------------------------------------------
// conversions

/// A JSON value as a Python object: objects as dicts, arrays as lists, integers as `int`, other
/// numbers as `float`, null as `None`.
fn to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else if let Some(u) = n.as_u64() {
                u.into_pyobject(py)?.into_any()
            } else {
                PyFloat::new(py, n.as_f64().unwrap_or(f64::NAN)).into_any()
            }
        }
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(a) => {
            let l = PyList::empty(py);
            for x in a {
                l.append(to_py(py, x)?)?;
            }
            l.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// A Python object (dict, list, tuple, str, bool, int, float, None) as a JSON value.
fn from_py(obj: &Bound<'_, PyAny>) -> PyResult<Value> {
    if obj.is_none() {
        return Ok(Value::Null);
    }
    if let Ok(b) = obj.downcast::<PyBool>() {
        return Ok(Value::Bool(b.is_true()));
    }
    if obj.is_instance_of::<PyInt>() {
        return Ok(Value::from(obj.extract::<i64>()?));
    }
    if let Ok(s) = obj.downcast::<PyString>() {
        return Ok(Value::String(s.to_cow()?.into_owned()));
    }
    if let Ok(d) = obj.downcast::<PyDict>() {
        let mut m = serde_json::Map::new();
        for (k, v) in d.iter() {
            m.insert(k.str()?.to_cow()?.into_owned(), from_py(&v)?);
        }
        return Ok(Value::Object(m));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        return Ok(Value::Array(
            obj.try_iter()?
                .map(|x| from_py(&x?))
                .collect::<PyResult<_>>()?,
        ));
    }
    if let Ok(x) = obj.extract::<f64>() {
        return Ok(serde_json::Number::from_f64(x)
            .map(Value::Number)
            .unwrap_or(Value::Null));
    }
    Err(PyTypeError::new_err(format!(
        "cannot read a {} in a controller description",
        obj.get_type().name()?
    )))
}

fn array<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_vec(py, v)
}

fn carray<'py>(py: Python<'py>, v: &[Complex64]) -> Bound<'py, PyArray1<Complex64>> {
    PyArray1::from_slice(py, v)
}

// ---------------------------------------------------------------------------------------------
// plants

/// A continuous-time plant `G(s)` (optionally with an input delay), from the library, a plant
/// file, a transfer function or zeros, poles and gain.
#[pyclass(module = "nmp._nmp", frozen)]
#[derive(Clone)]
struct Plant {
    inner: nmp::Plant,
}

#[pymethods]
impl Plant {
    /// The plant of a library spec (`"stage-case8"`, `"gantry:lm=0.3"`, `"ch6"`) or the path of
    /// a TOML plant file.
    #[staticmethod]
    fn from_spec(py: Python<'_>, spec: &str) -> PyResult<Self> {
        let spec = spec.to_string();
        let inner = detached(py, move || Ok(nmp::plants::from_spec(&spec)?))?;
        Ok(Plant { inner })
    }

    /// The plant `num(s)/den(s)`, coefficients in descending powers of `s`.
    #[staticmethod]
    #[pyo3(signature = (num, den, name = "tf"))]
    fn from_tf(num: Vec<f64>, den: Vec<f64>, name: &str) -> PyResult<Self> {
        let build = || -> Result<nmp::Plant, nmp::Error> {
            let tf = nmp::lti::Tf::from_descending(&num, &den)?;
            Ok(nmp::Plant::new(
                name,
                "transfer function",
                Default::default(),
                tf,
            )?)
        };
        Ok(Plant {
            inner: build().map_err(py_err)?,
        })
    }

    /// The plant `gain · Π(s - z) / Π(s - p)`.
    #[staticmethod]
    #[pyo3(signature = (zeros, poles, gain, name = "zpk"))]
    fn from_zpk(
        zeros: Vec<Complex64>,
        poles: Vec<Complex64>,
        gain: f64,
        name: &str,
    ) -> PyResult<Self> {
        let build = || -> Result<nmp::Plant, nmp::Error> {
            let zpk = nmp::lti::Zpk::new(zeros, poles, gain)?;
            Ok(nmp::Plant::from_zpk(
                name,
                "zeros, poles and gain",
                Default::default(),
                zpk,
            )?)
        };
        Ok(Plant {
            inner: build().map_err(py_err)?,
        })
    }

    /// The same plant with an input delay of `delay` seconds.
    fn with_delay(&self, delay: f64) -> PyResult<Self> {
        Ok(Plant {
            inner: self
                .inner
                .clone()
                .with_delay(delay)
                .map_err(|e| py_err(e.into()))?,
        })
    }

    /// The name (the spec it came from).
    #[getter]
    fn name(&self) -> &str {
        self.inner.name()
    }

    /// A line describing it.
    #[getter]
    fn description(&self) -> &str {
        self.inner.description()
    }

    /// The order `n` (degree of the denominator).
    #[getter]
    fn order(&self) -> usize {
        self.inner.order()
    }

    /// The input delay \[s\].
    #[getter]
    fn delay(&self) -> f64 {
        self.inner.delay()
    }

    /// Numerator coefficients, descending powers of `s` (float64 array).
    #[getter]
    fn num<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, self.inner.tf().num().coeffs_descending())
    }

    /// Denominator coefficients, descending powers of `s` (float64 array).
    #[getter]
    fn den<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, self.inner.tf().den().coeffs_descending())
    }

    /// The zeros (complex128 array).
    #[getter]
    fn zeros<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<Complex64>> {
        carray(py, self.inner.zpk().zeros())
    }

    /// The poles (complex128 array).
    #[getter]
    fn poles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<Complex64>> {
        carray(py, self.inner.zpk().poles())
    }

    /// The gain of the ZPK form.
    #[getter]
    fn gain(&self) -> f64 {
        self.inner.zpk().gain()
    }

    /// The ZOH discretization at `ts` (the delay left out): a dict with `ts`, `num` and `den`
    /// (descending powers of `z`, float64 arrays), `zeros` and `poles` (complex128 arrays) and
    /// `gain`.
    fn c2d<'py>(&self, py: Python<'py>, ts: f64) -> PyResult<Bound<'py, PyDict>> {
        let plant = &self.inner;
        let (tf, zpk) = detached(py, || {
            Ok((
                nmp::lti::c2d_zoh(plant.tf(), ts)?,
                nmp::lti::c2d_zoh_zpk(plant.zpk(), ts)?,
            ))
        })?;
        let d = PyDict::new(py);
        d.set_item("ts", ts)?;
        d.set_item("num", array(py, tf.num().coeffs_descending()))?;
        d.set_item("den", array(py, tf.den().coeffs_descending()))?;
        d.set_item("zeros", carray(py, zpk.zeros()))?;
        d.set_item("poles", carray(py, zpk.poles()))?;
        d.set_item("gain", zpk.gain())?;
        Ok(d)
    }

    /// The zeros of the ZOH discretization at `ts`, classified: a list of dicts with `z`
    /// (complex), `kind` (`"intrinsic"`, with the `continuous` zero it comes from, or
    /// `"discretization"`) and `unstable` (outside the unit circle).
    fn discrete_zeros<'py>(&self, py: Python<'py>, ts: f64) -> PyResult<Bound<'py, PyAny>> {
        let plant = &self.inner;
        let v = detached(py, || {
            let dz = nmp::lti::c2d_zoh_zpk(plant.zpk(), ts)?;
            let kinds = nmp::lti::classify_discrete_zeros(plant.zpk().zeros(), dz.zeros(), ts);
            serde_json::to_value(&kinds).map_err(|e| {
                nmp::Error::Ff(FfError::Internal(format!("JSON encoding failed: {e}")))
            })
        })?;
        to_py(py, &v)
    }

    /// The frequency response at `omega` \[rad/s\] (complex128 array): `G(jω)`, or with `ts`
    /// the ZOH discretization's `G_d(e^{jωT})` (the delay left out).
    #[pyo3(signature = (omega, ts = None))]
    fn freqresp<'py>(
        &self,
        py: Python<'py>,
        omega: Vec<f64>,
        ts: Option<f64>,
    ) -> PyResult<Bound<'py, PyArray1<Complex64>>> {
        let plant = &self.inner;
        let h = detached(py, || match ts {
            None => Ok(omega
                .iter()
                .map(|w| plant.zpk().freq_response(*w))
                .collect::<Vec<_>>()),
            Some(ts) => {
                let dz = nmp::lti::c2d_zoh_zpk(plant.zpk(), ts)?;
                Ok(omega.iter().map(|w| dz.freq_response(*w)).collect())
            }
        })?;
        Ok(carray(py, &h))
    }

    fn __repr__(&self) -> String {
        format!(
            "Plant('{}', order {}, {} zeros)",
            self.inner.name(),
            self.inner.order(),
            self.inner.zpk().zeros().len()
        )
    }
}

// ---------------------------------------------------------------------------------------------
// references

/// A reference `r(t)`: the polynomial step or piecewise polynomials.
#[pyclass(module = "nmp._nmp", frozen)]
#[derive(Clone)]
struct Reference {
    inner: PiecewisePolynomial,
    spec: String,
}

#[pymethods]
impl Reference {
    /// The reference of a spec: `step[:height=…,duration=…,degree=…,start=…]` or the path of a
    /// TOML reference file.
    #[staticmethod]
    fn from_spec(spec: &str) -> PyResult<Self> {
        Ok(Reference {
            inner: nmp::traj::from_spec(spec).map_err(|e| py_err(e.into()))?,
            spec: spec.to_string(),
        })
    }

    /// The polynomial step from 0 to `height` over `duration` seconds from `start`, of odd
    /// `degree` (its derivatives up to `(degree-1)/2` vanish at both ends).
    #[staticmethod]
    #[pyo3(signature = (height = 1.6e-3, duration = 0.05, degree = 15, start = 0.0))]
    fn step(height: f64, duration: f64, degree: usize, start: f64) -> PyResult<Self> {
        Self::from_spec(&format!(
            "step:height={height:e},duration={duration:e},degree={degree},start={start:e}"
        ))
    }

    /// Piecewise polynomials: piece `i` holds on `[knots[i], knots[i+1])`, its coefficients in
    /// ascending powers of `t - knots[i]`; after the last knot the last piece's value at it is
    /// held.
    #[staticmethod]
    fn piecewise(knots: Vec<f64>, pieces: Vec<Vec<f64>>) -> PyResult<Self> {
        let n = pieces.len();
        let pieces = pieces.into_iter().map(nmp::poly::Poly::new).collect();
        Ok(Reference {
            inner: PiecewisePolynomial::new(knots, pieces).map_err(|e| py_err(e.into()))?,
            spec: format!("piecewise polynomial ({n} pieces)"),
        })
    }

    /// The spec it came from (as the records show it).
    #[getter]
    fn spec(&self) -> &str {
        &self.spec
    }

    /// Start of the motion \[s\].
    #[getter]
    fn start(&self) -> f64 {
        self.inner.start()
    }

    /// End of the motion \[s\].
    #[getter]
    fn end(&self) -> f64 {
        self.inner.end()
    }

    /// The value held after the motion.
    #[getter]
    fn final_value(&self) -> f64 {
        self.inner.final_value()
    }

    /// The largest polynomial degree.
    #[getter]
    fn degree(&self) -> usize {
        self.inner.degree()
    }

    /// The `derivative`-th derivative at the times `t` (float64 array).
    #[pyo3(signature = (t, derivative = 0))]
    fn eval<'py>(
        &self,
        py: Python<'py>,
        t: Vec<f64>,
        derivative: usize,
    ) -> Bound<'py, PyArray1<f64>> {
        array(
            py,
            t.iter().map(|x| self.inner.eval(*x, derivative)).collect(),
        )
    }

    fn __repr__(&self) -> String {
        format!("Reference('{}')", self.spec)
    }
}

// ---------------------------------------------------------------------------------------------
// arguments shared by the functions

/// A plant argument: a `Plant` or a spec string.
fn plant_arg(obj: &Bound<'_, PyAny>) -> PyResult<nmp::Plant> {
    if let Ok(p) = obj.downcast::<Plant>() {
        return Ok(p.get().inner.clone());
    }
    if let Ok(s) = obj.extract::<String>() {
        return nmp::plants::from_spec(&s).map_err(|e| py_err(e.into()));
    }
    Err(PyTypeError::new_err(
        "plant must be a nmp.Plant, a spec string or a transfer function with num and den",
    ))
}

/// A reference argument (`None`: the default step, raised to degree `2n-1` for `n > 8`, as in
/// the CLI) with the spec the records show.
fn traj_arg(
    obj: Option<&Bound<'_, PyAny>>,
    order: usize,
) -> PyResult<(String, PiecewisePolynomial)> {
    let spec = match obj {
        Some(o) if !o.is_none() => {
            if let Ok(r) = o.downcast::<Reference>() {
                let r = r.get();
                return Ok((r.spec.clone(), r.inner.clone()));
            }
            o.extract::<String>().map_err(|_| {
                PyTypeError::new_err("traj must be a nmp.Reference or a reference spec string")
            })?
        }
        _ => nmp::traj::DEFAULT_STEP_SPEC.to_string(),
    };
    let spec = nmp::traj::step_spec_for_order(&spec, order);
    let r = nmp::traj::from_spec(&spec).map_err(|e| py_err(e.into()))?;
    Ok((spec, r))
}

/// The feedback controller of a `controller=` argument: `None` the automatic PID at `pm`, a
/// dict the contents of a controller file, otherwise the path of one.
#[derive(Clone)]
enum ControllerArg {
    Automatic,
    Toml(String),
    File(std::path::PathBuf),
}

fn controller_arg(obj: Option<&Bound<'_, PyAny>>) -> PyResult<ControllerArg> {
    let Some(o) = obj.filter(|o| !o.is_none()) else {
        return Ok(ControllerArg::Automatic);
    };
    if o.is_instance_of::<PyDict>() {
        let v = from_py(o)?;
        let text = toml::to_string(&v).map_err(|e| {
            PyValueError::new_err(format!("controller: not a controller description: {e}"))
        })?;
        return Ok(ControllerArg::Toml(text));
    }
    Ok(ControllerArg::File(
        o.extract::<std::path::PathBuf>().map_err(|_| {
            PyTypeError::new_err("controller must be a dict or the path of a controller file")
        })?,
    ))
}

impl ControllerArg {
    fn design(&self, plant: &nmp::Plant, ts: f64, pm: f64) -> Result<PidDesign, nmp::Error> {
        Ok(match self {
            ControllerArg::Automatic => design_pid(plant, ts, pm)?,
            ControllerArg::Toml(t) => nmp::control::user::from_toml_str(t, "<dict>", plant, ts)?,
            ControllerArg::File(p) => nmp::control::user::from_file(p, plant, ts)?,
        })
    }
}

/// The limits of `**limits` (frame_samples, redundancy, mode, umax, umin, ymax, ymin, emax,
/// emin, objective).
fn limits_arg(kw: Option<&Bound<'_, PyDict>>) -> PyResult<Limits> {
    let mut l = Limits::default();
    let Some(kw) = kw else { return Ok(l) };
    for (k, v) in kw.iter() {
        let key: String = k.extract()?;
        let f = || -> PyResult<Option<f64>> { v.extract() };
        match key.as_str() {
            "frame_samples" => l.frame_samples = v.extract()?,
            "redundancy" => l.redundancy = v.extract()?,
            "mode" => l.mode = v.extract()?,
            "umax" => l.umax = f()?,
            "umin" => l.umin = f()?,
            "ymax" => l.ymax = f()?,
            "ymin" => l.ymin = f()?,
            "emax" => l.emax = f()?,
            "emin" => l.emin = f()?,
            "objective" => l.objective = v.extract()?,
            other => {
                return Err(PyTypeError::new_err(format!(
                    "unexpected keyword argument '{other}' (limits: frame_samples, redundancy, mode, umax, umin, ymax, ymin, emax, emin, objective)"
                )));
            }
        }
    }
    Ok(l)
}

fn methods_arg(list: Option<Vec<String>>) -> Result<Option<Vec<Method>>, nmp::Error> {
    let Some(list) = list else { return Ok(None) };
    let m = list
        .iter()
        .map(|s| Method::parse(s))
        .collect::<Result<Vec<_>, _>>()?;
    if m.is_empty() {
        return Err(bad("methods is empty"));
    }
    Ok(Some(m))
}

/// A problem as the CLI's `simulate` and `design` set it up.
fn problem<'a>(
    plant: &'a nmp::Plant,
    r: &'a PiecewisePolynomial,
    ts: f64,
    preactuation: Option<f64>,
    until: Option<f64>,
    max_samples: Option<usize>,
    limits: &Limits,
) -> Result<Problem<'a>, nmp::Error> {
    let mut p = Problem::new(plant, r, ts, preactuation)?;
    if let Some(t) = until {
        contract::set_until(&mut p, t)?;
    }
    if let Some(b) = max_samples {
        p.sample_budget = b;
    }
    limits.apply(&mut p)?;
    Ok(p)
}

// ---------------------------------------------------------------------------------------------
// design and simulate

/// Designs the feedforward `method` for `plant` and the reference `traj` at `ts`; returns a
/// dict: `t`, `u`, `y_nominal` (float64 arrays of one length: the input table from `t[0]`, held
/// for one sample each, and the design model's output at the same samples), `u_final` (held
/// after the table), `k0` (index of the first sample), `method`, `ts` and `diagnostics`
/// (`frame_samples`, `preactuation_time`, `preview_samples`, `lifted_condition_number`,
/// `lifted_condition_number_balanced`, `shift`, `notes`).
#[pyfunction]
#[pyo3(signature = (plant, method, ts = DEFAULT_TS, traj = None, preactuation = None, until = None, max_samples = None, **limits))]
#[allow(clippy::too_many_arguments)]
fn design<'py>(
    py: Python<'py>,
    plant: &Bound<'py, PyAny>,
    method: &str,
    ts: f64,
    traj: Option<&Bound<'py, PyAny>>,
    preactuation: Option<f64>,
    until: Option<f64>,
    max_samples: Option<usize>,
    limits: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let plant = plant_arg(plant)?;
    let (_, r) = traj_arg(traj, plant.order())?;
    let limits = limits_arg(limits)?;
    let ff = detached(py, || {
        let m = Method::parse(method)?;
        let p = problem(&plant, &r, ts, preactuation, until, max_samples, &limits)?;
        Ok(ff_design(m, &p)?)
    })?;
    let d = PyDict::new(py);
    let t: Vec<f64> = (0..ff.u.len()).map(|i| ff.time(i)).collect();
    d.set_item("t", array(py, t))?;
    d.set_item("u", PyArray1::from_slice(py, &ff.u))?;
    d.set_item("y_nominal", PyArray1::from_slice(py, &ff.y_nominal))?;
    d.set_item("u_final", ff.u_final)?;
    d.set_item("k0", ff.k0)?;
    d.set_item("method", ff.method.name())?;
    d.set_item("ts", ff.ts)?;
    let g = PyDict::new(py);
    g.set_item("frame_samples", ff.frame_samples)?;
    g.set_item("preactuation_time", ff.preactuation_time)?;
    g.set_item("preview_samples", ff.preview_samples)?;
    g.set_item("lifted_condition_number", ff.lifted_condition_number)?;
    g.set_item(
        "lifted_condition_number_balanced",
        ff.lifted_condition_number_balanced,
    )?;
    g.set_item("shift", ff.shift)?;
    g.set_item("notes", ff.notes.clone())?;
    d.set_item("diagnostics", g)?;
    Ok(d)
}

/// Designs `method` and simulates the 2-DOF loop (the CLI's `nmp simulate`); returns a dict:
/// `metrics` (the record of `nmp simulate --json`: errors, peak inputs, the feedback's margins),
/// `trace` (float64 arrays at the samples: `t`, `r`, `y`, `y_nominal`, `u_ff`, `u_fb`, `u`,
/// `error`) and `intersample` (`t`, `r`, `y`, `error` on the fine grid).
///
/// `feedback=False` runs the feedforward alone; otherwise the loop is closed with `controller`
/// (a dict with the contents of a controller file, or its path) or, without one, the automatic
/// PID designed for `phase_margin` degrees.
#[pyfunction]
#[pyo3(signature = (plant, method, ts = DEFAULT_TS, traj = None, preactuation = None, until = None, feedback = true, controller = None, phase_margin = DEFAULT_PHASE_MARGIN_DEG, true_plant = None, wrong_error = false, max_samples = None, **limits))]
#[allow(clippy::too_many_arguments)]
fn simulate<'py>(
    py: Python<'py>,
    plant: &Bound<'py, PyAny>,
    method: &str,
    ts: f64,
    traj: Option<&Bound<'py, PyAny>>,
    preactuation: Option<f64>,
    until: Option<f64>,
    feedback: bool,
    controller: Option<&Bound<'py, PyAny>>,
    phase_margin: f64,
    true_plant: Option<&Bound<'py, PyAny>>,
    wrong_error: bool,
    max_samples: Option<usize>,
    limits: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let plant = plant_arg(plant)?;
    let (spec, r) = traj_arg(traj, plant.order())?;
    let truth = true_plant
        .filter(|t| !t.is_none())
        .map(plant_arg)
        .transpose()?;
    let controller = controller_arg(controller)?;
    let limits = limits_arg(limits)?;
    let (record, tr) = detached(py, || {
        let m = Method::parse(method)?;
        let p = problem(&plant, &r, ts, preactuation, until, max_samples, &limits)?;
        let ff = ff_design(m, &p)?;
        let fb = if feedback {
            Some(controller.design(&plant, p.ts, phase_margin)?)
        } else {
            None
        };
        let opts = SimOptions {
            feedback: fb.as_ref(),
            error_mode: if wrong_error {
                ErrorMode::Reference
            } else {
                ErrorMode::Nominal
            },
            true_plant: truth.as_ref(),
            ..Default::default()
        };
        let tr = sim_run(&p, &ff, &opts)?;
        let mut v = contract::simulate_record(&ff, &metrics(&p, &tr), fb.as_ref());
        v["plant"] = Value::from(plant.name());
        v["traj"] = Value::from(spec.as_str());
        Ok((v, tr))
    })?;
    let d = PyDict::new(py);
    d.set_item("metrics", to_py(py, &record)?)?;
    let n = tr.y.len();
    let trace = PyDict::new(py);
    trace.set_item("t", array(py, (0..n).map(|i| tr.time(i)).collect()))?;
    trace.set_item("r", PyArray1::from_slice(py, &tr.r))?;
    trace.set_item("y", PyArray1::from_slice(py, &tr.y))?;
    trace.set_item("y_nominal", PyArray1::from_slice(py, &tr.y_nominal))?;
    trace.set_item("u_ff", PyArray1::from_slice(py, &tr.u_ff))?;
    trace.set_item("u_fb", PyArray1::from_slice(py, &tr.u_fb))?;
    trace.set_item(
        "u",
        array(py, (0..n).map(|i| tr.u_ff[i] + tr.u_fb[i]).collect()),
    )?;
    trace.set_item(
        "error",
        array(py, (0..n).map(|i| tr.r[i] - tr.y[i]).collect()),
    )?;
    d.set_item("trace", trace)?;
    let fine = PyDict::new(py);
    let m = tr.y_fine.len();
    let t0 = tr.k0 as f64 * tr.ts;
    let step = tr.ts / tr.substeps as f64;
    fine.set_item(
        "t",
        array(py, (0..m).map(|j| t0 + j as f64 * step).collect()),
    )?;
    fine.set_item("r", PyArray1::from_slice(py, &tr.r_fine))?;
    fine.set_item("y", PyArray1::from_slice(py, &tr.y_fine))?;
    fine.set_item(
        "error",
        array(py, (0..m).map(|j| tr.r_fine[j] - tr.y_fine[j]).collect()),
    )?;
    d.set_item("intersample", fine)?;
    Ok(d)
}

// ---------------------------------------------------------------------------------------------
// studies: the records of the CLI's --json

/// Every method (or `methods`) on one plant and move in the loop with the feedback (the CLI's
/// `nmp compare --json`, as a dict).
#[pyfunction]
#[pyo3(signature = (plant = None, traj = None, ts = DEFAULT_TS, methods = None, controller = None, phase_margin = DEFAULT_PHASE_MARGIN_DEG, preactuation = None, **limits))]
#[allow(clippy::too_many_arguments)]
fn compare<'py>(
    py: Python<'py>,
    plant: Option<&Bound<'py, PyAny>>,
    traj: Option<&Bound<'py, PyAny>>,
    ts: f64,
    methods: Option<Vec<String>>,
    controller: Option<&Bound<'py, PyAny>>,
    phase_margin: f64,
    preactuation: Option<f64>,
    limits: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let plant = match plant {
        Some(p) if !p.is_none() => plant_arg(p)?,
        _ => nmp::plants::from_spec("stage-case8").map_err(|e| py_err(e.into()))?,
    };
    let (spec, r) = traj_arg(traj, plant.order())?;
    let controller = controller_arg(controller)?;
    let limits = limits_arg(limits)?;
    let v = interruptible(py, move || {
        let methods = methods_arg(methods)?.unwrap_or_else(|| Method::ALL.to_vec());
        let mut p = Problem::new(&plant, &r, ts, None)?;
        limits.apply(&mut p)?;
        let fb = controller.design(&plant, p.ts, phase_margin)?;
        let c = nmp::study::compare(&p, &methods, &fb, preactuation)?;
        Ok(contract::compare_record(&plant, &spec, &p, &c, &fb))
    })?;
    to_py(py, &v)
}

/// Chapter 9's guide for the preactuation `preactuation_budget` \[s\] (`None` unlimited, 0
/// none) within `umax`/`emax` (the CLI's `nmp advise --json`, as a dict).
#[pyfunction]
#[pyo3(signature = (plant, traj = None, ts = DEFAULT_TS, preactuation_budget = None, controller = None, **limits))]
fn advise<'py>(
    py: Python<'py>,
    plant: &Bound<'py, PyAny>,
    traj: Option<&Bound<'py, PyAny>>,
    ts: f64,
    preactuation_budget: Option<f64>,
    controller: Option<&Bound<'py, PyAny>>,
    limits: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let plant = plant_arg(plant)?;
    let (spec, r) = traj_arg(traj, plant.order())?;
    let controller = controller_arg(controller)?;
    let limits = limits_arg(limits)?;
    let v = interruptible(py, move || {
        let mut base = Problem::new(&plant, &r, ts, None)?;
        limits.apply(&mut base)?;
        let fb = controller.design(&plant, base.ts, DEFAULT_PHASE_MARGIN_DEG)?;
        let advice = nmp::study::advise(&base, &fb, preactuation_budget, limits.umax, limits.emax)?;
        Ok(contract::advise_record(&plant, &spec, &base, &advice))
    })?;
    to_py(py, &v)
}

/// The largest error against the preactuation time (the CLI's `nmp sweep --json`, as a dict):
/// `preactuation=(FROM, TO, COUNT)`, in units of τ with `in_tau` (the default), else seconds.
#[pyfunction]
#[pyo3(signature = (plant = None, methods = None, preactuation = (0.5, 8.0, 16), in_tau = true, traj = None, ts = DEFAULT_TS, controller = None))]
#[allow(clippy::too_many_arguments)]
fn sweep<'py>(
    py: Python<'py>,
    plant: Option<&Bound<'py, PyAny>>,
    methods: Option<Vec<String>>,
    preactuation: (f64, f64, usize),
    in_tau: bool,
    traj: Option<&Bound<'py, PyAny>>,
    ts: f64,
    controller: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let plant = match plant {
        Some(p) if !p.is_none() => plant_arg(p)?,
        _ => nmp::plants::from_spec("stage-case8").map_err(|e| py_err(e.into()))?,
    };
    let (spec, r) = traj_arg(traj, plant.order())?;
    let controller = controller_arg(controller)?;
    let methods = methods.unwrap_or_else(|| {
        ["pptc-truncated", "cpmi-truncated", "tsa", "fpptc"]
            .map(String::from)
            .to_vec()
    });
    let v = interruptible(py, move || {
        let methods = methods_arg(Some(methods))?.unwrap_or_default();
        let base = Problem::new(&plant, &r, ts, None)?;
        let (from, to, count) = preactuation;
        let times = contract::sweep_times(&base, from, to, count, in_tau)?;
        let fb = controller.design(&plant, base.ts, DEFAULT_PHASE_MARGIN_DEG)?;
        let points = nmp::study::sweep(&base, &methods, &times, &fb, &|| {})?;
        Ok(contract::sweep_record(
            &plant, &spec, &base, &methods, &points,
        ))
    })?;
    to_py(py, &v)
}

/// Every method designed on the nominal plant and run on perturbed plants, with sensor
/// quantization and noise, and/or the sensitivity sweep of one parameter (the CLI's `nmp
/// robust --json`, as a dict; [`nmp::study::robust`]). `perturb` as `"gain=5%,wn=3%,zeta=30%,
/// delay=0:200e-6"`, `sweep` as `"pole2.wn:-10%:10%:21"`, `distribution` `"uniform"` (the
/// default) or `"normal"`. `max_seconds` is the time budget: the first runs are timed and a
/// study estimated to take longer is refused (`ValueError` with the estimate) before it goes
/// on.
#[pyfunction]
#[pyo3(signature = (plant = None, perturb = None, methods = None, samples = 500, seed = 1, distribution = "uniform", quantization = 0.0, noise = 0.0, sweep = None, traj = None, ts = DEFAULT_TS, preactuation = None, controller = None, phase_margin = DEFAULT_PHASE_MARGIN_DEG, max_seconds = nmp::study::robust::DEFAULT_MAX_SECONDS, **limits))]
#[allow(clippy::too_many_arguments)]
fn robust<'py>(
    py: Python<'py>,
    plant: Option<&Bound<'py, PyAny>>,
    perturb: Option<String>,
    methods: Option<Vec<String>>,
    samples: usize,
    seed: u64,
    distribution: &str,
    quantization: f64,
    noise: f64,
    sweep: Option<String>,
    traj: Option<&Bound<'py, PyAny>>,
    ts: f64,
    preactuation: Option<f64>,
    controller: Option<&Bound<'py, PyAny>>,
    phase_margin: f64,
    max_seconds: f64,
    limits: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    use nmp::study::robust::{Distribution, Perturbation, RobustSettings, SweepGrid};
    let plant = match plant {
        Some(p) if !p.is_none() => plant_arg(p)?,
        _ => nmp::plants::from_spec("stage-case8").map_err(|e| py_err(e.into()))?,
    };
    let (spec, r) = traj_arg(traj, plant.order())?;
    let controller = controller_arg(controller)?;
    let limits = limits_arg(limits)?;
    let distribution = Distribution::parse(distribution).map_err(|e| py_err(e.into()))?;
    let v = interruptible(py, move || {
        let perturbation = perturb.as_deref().map(Perturbation::parse).transpose()?;
        let grid = sweep.as_deref().map(SweepGrid::parse).transpose()?;
        let settings = RobustSettings {
            perturbation: perturbation.unwrap_or_default(),
            distribution,
            samples,
            seed,
            quantization,
            noise_rms: noise,
            max_seconds,
        };
        // refused before the feedback is designed (the sensor and the budget first, as the
        // CLI does)
        settings.check_sensor()?;
        if perturbation.is_none() && grid.is_none() {
            return Err(bad(
                "give perturb (e.g. \"wn=3%\"), sweep (\"PARAM:FROM:TO:N\"), or both",
            ));
        }
        if perturbation.is_some() {
            settings.check()?;
        }
        let methods =
            methods_arg(methods)?.unwrap_or_else(|| nmp::study::robust::DEFAULT_METHODS.to_vec());
        let mut p = Problem::new(&plant, &r, ts, None)?;
        limits.apply(&mut p)?;
        let fb = controller.design(&plant, p.ts, phase_margin)?;
        let study = match perturbation {
            Some(_) => Some(nmp::study::robust::robust(
                &p,
                &methods,
                &fb,
                preactuation,
                &settings,
                &|| {},
            )?),
            None => None,
        };
        let sens = match &grid {
            Some(g) => Some(nmp::study::robust::sensitivity(
                &p,
                &methods,
                &fb,
                preactuation,
                g,
                &settings,
                &|| {},
            )?),
            None => None,
        };
        Ok(contract::robust_record(
            &plant,
            &spec,
            p.ts,
            perturb.as_deref().unwrap_or_default(),
            &settings,
            study.as_ref(),
            sens.as_ref(),
        ))
    })?;
    to_py(py, &v)
}

/// The multirate feedforward realizations and Table 6.1 (the CLI's `nmp mrff --json`, as a
/// dict).
#[pyfunction]
#[pyo3(signature = (plant = None, ts = DEFAULT_TS, traj = None))]
fn mrff<'py>(
    py: Python<'py>,
    plant: Option<&Bound<'py, PyAny>>,
    ts: f64,
    traj: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let plant = match plant {
        Some(p) if !p.is_none() => plant_arg(p)?,
        _ => nmp::plants::from_spec("ch6").map_err(|e| py_err(e.into()))?,
    };
    let (_, r) = traj_arg(traj, plant.order())?;
    let v = interruptible(py, move || {
        let p = Problem::new(&plant, &r, ts, None)?;
        Ok(nmp::study::MrffStudy::run(&p)?.record)
    })?;
    to_py(py, &v)
}

/// The damped wave model of a chamber and its wave cancellation filter (the CLI's `nmp wave
/// --json`, as a dict).
#[pyfunction]
#[pyo3(signature = (length = 2.2, position = 0.0, k1 = 0.92, k2 = 0.92, c0 = 343.4, modes = 3, points = 0, crossover = None, traces = false))]
#[allow(clippy::too_many_arguments)]
fn wave<'py>(
    py: Python<'py>,
    length: f64,
    position: f64,
    k1: f64,
    k2: f64,
    c0: f64,
    modes: usize,
    points: usize,
    crossover: Option<f64>,
    traces: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let req = nmp::study::WaveRequest {
        length,
        position,
        k1,
        k2,
        c0,
        modes,
        points,
        crossover,
        traces,
    };
    let v = interruptible(py, move || Ok(nmp::study::WaveStudy::run(&req)?.record()?))?;
    to_py(py, &v)
}

/// The pneumatic scan stage with the modified Smith predictor (the CLI's `nmp pneumatic
/// --json`, as a dict).
#[pyfunction]
#[pyo3(signature = (delay = 10e-3, velocity = 0.1, disturbance = 1e4, traces = false))]
fn pneumatic<'py>(
    py: Python<'py>,
    delay: f64,
    velocity: f64,
    disturbance: f64,
    traces: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let req = nmp::study::PneumaticRequest {
        delay,
        velocity,
        disturbance,
        traces,
    };
    let v = interruptible(
        py,
        move || Ok(nmp::study::PneumaticStudy::run(&req)?.record()),
    )?;
    to_py(py, &v)
}

/// The feedforward methods: a list of `(name, summary)`.
#[pyfunction]
fn methods() -> Vec<(&'static str, &'static str)> {
    nmp::ff::METHODS
        .iter()
        .map(|i| (i.name, i.summary))
        .collect()
}

/// The built-in plants: a list of `(spec, description)`.
#[pyfunction]
fn plants() -> Vec<(&'static str, &'static str)> {
    nmp::plants::catalog()
}

/// Panics on purpose (for the tests: a panic must arrive as `RuntimeError`).
#[pyfunction]
fn _panic_for_tests(py: Python<'_>) -> PyResult<()> {
    detached(py, || -> Result<(), nmp::Error> {
        panic!("a panic raised on purpose")
    })
}

#[pymodule]
fn _nmp(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("InfeasibleError", m.py().get_type::<InfeasibleError>())?;
    m.add("DEFAULT_TS", DEFAULT_TS)?;
    m.add("DEFAULT_TRAJ", nmp::traj::DEFAULT_STEP_SPEC)?;
    m.add("DEFAULT_PHASE_MARGIN_DEG", DEFAULT_PHASE_MARGIN_DEG)?;
    m.add(
        "DEFAULT_MAX_SECONDS",
        nmp::study::robust::DEFAULT_MAX_SECONDS,
    )?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<Plant>()?;
    m.add_class::<Reference>()?;
    m.add_function(wrap_pyfunction!(design, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(advise, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(robust, m)?)?;
    m.add_function(wrap_pyfunction!(mrff, m)?)?;
    m.add_function(wrap_pyfunction!(wave, m)?)?;
    m.add_function(wrap_pyfunction!(pneumatic, m)?)?;
    m.add_function(wrap_pyfunction!(methods, m)?)?;
    m.add_function(wrap_pyfunction!(plants, m)?)?;
    m.add_function(wrap_pyfunction!(_panic_for_tests, m)?)?;
    Ok(())
}
