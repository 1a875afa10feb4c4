//! `nmp._nmp`: the compiled core of the `nmp` Python package.
//!
//! Every function calls the library (`nmp::plants`, `nmp::ff`, `nmp::sim`, `nmp::study`) the
//! way the CLI does and renders its results as Python objects: numpy arrays for signals, and
//! the records of [`nmp::study::request`] (the CLI's `--json`) as dicts and lists with the
//! same keys. The bindings hold no logic of their own.
//!
//! Errors: the library's verdicts on the input raise `ValueError` with the library's message
//! (the line the CLI prints after `nmp: `), infeasible constraints `nmp.InfeasibleError` (a
//! `ValueError`), internal failures and panics `RuntimeError`; no panic reaches the
//! interpreter. The GIL is released while the library computes.
//!
//! The studies ([`nmp::study::Study`], listed by [`nmp::for_each_study!`]) are one generic
//! function, `study`: the keyword arguments parsed into the request (`request`), the study
//! run in a worker thread that gives way to Ctrl-C (`KeyboardInterrupt`; the worker finishes
//! its computation in the background and its result is dropped), its record returned.
//! `run_study(name, **kwargs)` dispatches on the name, and each study is also `_nmp.NAME`
//! (`run_study` bound to it); nothing here lists the studies. `design`, `export`, `simulate`,
//! `learn_from_trial` and `fit` return more than a record and keep their own functions, parsed
//! by the same `request`.

use nmp::control::DEFAULT_PHASE_MARGIN_DEG;
use nmp::ff::FfError;
use nmp::study::Study;
use nmp::study::export::ExportRequest;
use nmp::study::fit::FitRequest;
use nmp::study::learn::LearnRequest;
use nmp::study::request::{
    ControllerSource, DesignRequest, PlantSource, Setup, SimulateRequest, TrajSource,
};
use nmp::traj::PiecewisePolynomial;
use num_complex::Complex64;
use numpy::PyArray1;
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::Duration;

create_exception!(
    _nmp,
    InfeasibleError,
    PyValueError,
    "No input meets the constraints (bounds on the input, output or error, or the preactuation budget)."
);

use nmp::study::request::DEFAULT_TS;

// ---------------------------------------------------------------------------------------------
// errors and the GIL

/// The Python exception of a library error.
fn py_err(e: nmp::Error) -> PyErr {
    // the settings the message names are this package's keywords
    let msg = e.with_settings_as(str::to_string);
    match &e {
        nmp::Error::Ff(FfError::Infeasible(_)) => InfeasibleError::new_err(msg),
        _ if e.is_internal() => PyRuntimeError::new_err(msg),
        _ => PyValueError::new_err(msg),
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

/// Runs `f` with the GIL held (work too short to release it for); a panic becomes a
/// `RuntimeError`, never pyo3's `PanicException`.
fn guarded<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|p| Err(panic_err(p)))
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
            inner: guarded(|| build().map_err(py_err))?,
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
            inner: guarded(|| build().map_err(py_err))?,
        })
    }

    /// The same plant with an input delay of `delay` seconds.
    fn with_delay(&self, delay: f64) -> PyResult<Self> {
        guarded(|| {
            Ok(Plant {
                inner: self
                    .inner
                    .clone()
                    .with_delay(delay)
                    .map_err(|e| py_err(e.into()))?,
            })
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
        record(py, &v)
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
        guarded(|| {
            Ok(Reference {
                inner: nmp::traj::from_spec(spec).map_err(|e| py_err(e.into()))?,
                spec: spec.to_string(),
            })
        })
    }

    /// The polynomial step from 0 to `height` over `duration` seconds from `start`, of odd
    /// `degree` (its derivatives up to `(degree-1)/2` vanish at both ends; the library refuses
    /// any other degree, a negative one included, in its words).
    #[staticmethod]
    #[pyo3(signature = (height = 1.6e-3, duration = 0.05, degree = 15, start = 0.0))]
    fn step(height: f64, duration: f64, degree: i64, start: f64) -> PyResult<Self> {
        Self::from_spec(&format!(
            "step:height={height:e},duration={duration:e},degree={degree},start={start:e}"
        ))
    }

    /// Piecewise polynomials: piece `i` holds on `[knots[i], knots[i+1])`, its coefficients in
    /// ascending powers of `t - knots[i]`; after the last knot the last piece's value at it is
    /// held.
    #[staticmethod]
    fn piecewise(knots: Vec<f64>, pieces: Vec<Vec<f64>>) -> PyResult<Self> {
        guarded(|| {
            let n = pieces.len();
            let pieces = pieces.into_iter().map(nmp::poly::Poly::new).collect();
            Ok(Reference {
                inner: PiecewisePolynomial::new(knots, pieces).map_err(|e| py_err(e.into()))?,
                spec: format!("piecewise polynomial ({n} pieces)"),
            })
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

    /// The `derivative`-th derivative at the times `t` (float64 array); a negative order is a
    /// `ValueError`.
    #[pyo3(signature = (t, derivative = 0))]
    fn eval<'py>(
        &self,
        py: Python<'py>,
        t: Vec<f64>,
        derivative: i64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let derivative = usize::try_from(derivative).map_err(|_| {
            PyValueError::new_err(format!(
                "derivative order must be >= 0 (0: the value, 1: the velocity, ...), got {derivative}"
            ))
        })?;
        let v = guarded(|| Ok(t.iter().map(|x| self.inner.eval(*x, derivative)).collect()))?;
        Ok(array(py, v))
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
        return guarded(|| nmp::plants::from_spec(&s).map_err(|e| py_err(e.into())));
    }
    Err(PyTypeError::new_err(
        "plant must be a nmp.Plant, a spec string or a transfer function with num and den",
    ))
}

/// The reference of a `traj=` argument: a `Reference` (with its spec) or a spec string.
fn traj_source(obj: &Bound<'_, PyAny>) -> PyResult<TrajSource> {
    if let Ok(r) = obj.downcast::<Reference>() {
        let r = r.get();
        return Ok(TrajSource::Given {
            spec: r.spec.clone(),
            reference: Box::new(r.inner.clone()),
        });
    }
    obj.extract::<String>().map(TrajSource::Spec).map_err(|_| {
        PyTypeError::new_err("traj must be a nmp.Reference or a reference spec string")
    })
}

/// The feedback controller of a `controller=` argument: `None` the automatic PID, a dict the
/// contents of a controller file, otherwise the path of one.
fn controller_arg(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<ControllerSource>> {
    let Some(o) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    if o.is_instance_of::<PyDict>() {
        let v: Value = pythonize::depythonize(o).map_err(|e| {
            PyTypeError::new_err(format!("controller: not a controller description: {e}"))
        })?;
        let text = toml::to_string(&v).map_err(|e| {
            PyValueError::new_err(format!("controller: not a controller description: {e}"))
        })?;
        return Ok(Some(ControllerSource::Toml {
            text,
            origin: "<dict>".into(),
        }));
    }
    Ok(Some(ControllerSource::File(
        o.extract::<std::path::PathBuf>().map_err(|_| {
            PyTypeError::new_err("controller must be a dict or the path of a controller file")
        })?,
    )))
}

// ---------------------------------------------------------------------------------------------
// the studies' requests: keyword arguments in, through serde

/// A request the keyword arguments deserialize into: the plain values through `pythonize`, the
/// arguments that may be Python objects (a `Plant`, a `Reference`, a controller dict) set here
/// in the slots the request gives them.
///
/// Every study is one ([`Study`] has the slots). The two requests that are not studies, the
/// design's and the export's (their functions return a table and a header, not a study's
/// record), are parsed the same way through the local wrappers [`Design`] and [`Export`],
/// which give their slots: an `impl` for `DesignRequest` itself would overlap the one for
/// every study (rustc cannot rule out that `nmp` makes it a `Study`), one for a local type
/// does not.
trait Request: Default + Serialize + DeserializeOwned {
    /// The plant, reference and sampling period, where the request takes them.
    fn setup_slot(&mut self) -> Option<&mut Setup>;
    /// The controller, where the request takes one.
    fn controller_slot(&mut self) -> Option<&mut Option<ControllerSource>>;
    /// The plant driven instead of the model, where the request takes one.
    fn true_plant_slot(&mut self) -> Option<&mut Option<PlantSource>>;
}

impl<S: Study> Request for S {
    fn setup_slot(&mut self) -> Option<&mut Setup> {
        self.setup_mut()
    }
    fn controller_slot(&mut self) -> Option<&mut Option<ControllerSource>> {
        self.controller_mut()
    }
    fn true_plant_slot(&mut self) -> Option<&mut Option<PlantSource>> {
        self.true_plant_mut()
    }
}

/// The request of `design` ([`DesignRequest`], the same keys: `serde(transparent)`).
#[derive(Default, Serialize, Deserialize)]
#[serde(transparent)]
struct Design(DesignRequest);

impl Request for Design {
    fn setup_slot(&mut self) -> Option<&mut Setup> {
        Some(&mut self.0.setup)
    }
    fn controller_slot(&mut self) -> Option<&mut Option<ControllerSource>> {
        None
    }
    fn true_plant_slot(&mut self) -> Option<&mut Option<PlantSource>> {
        None
    }
}

/// The request of `export` ([`ExportRequest`], the same keys: `serde(transparent)`).
#[derive(Default, Serialize, Deserialize)]
#[serde(transparent)]
struct Export(ExportRequest);

impl Request for Export {
    fn setup_slot(&mut self) -> Option<&mut Setup> {
        Some(&mut self.0.design.setup)
    }
    fn controller_slot(&mut self) -> Option<&mut Option<ControllerSource>> {
        Some(&mut self.0.feedback_settings.controller)
    }
    fn true_plant_slot(&mut self) -> Option<&mut Option<PlantSource>> {
        None
    }
}

/// The default of a request as a JSON object: its keys are the keys the request takes (every
/// field is written, the flattened groups' too).
fn default_record<R: Request>() -> PyResult<serde_json::Map<String, Value>> {
    match serde_json::to_value(R::default()) {
        Ok(Value::Object(m)) => Ok(m),
        _ => Err(PyRuntimeError::new_err(
            "internal error: a request's default is not a record",
        )),
    }
}

/// Whether the request takes the JSON value `v` for `key` (the other keys at their defaults):
/// serde's message where it does not. The types of the keywords are checked this way, against
/// the request itself, before pythonize converts them (pythonize reads a bool as the value's
/// truth, and its errors for an unsigned count are Python's `OverflowError`, without the key).
fn takes<R: Request>(key: &str, v: Value) -> Result<(), String> {
    let mut m = serde_json::Map::new();
    m.insert(key.to_string(), v);
    serde_json::from_value::<R>(Value::Object(m))
        .map(drop)
        .map_err(|e| e.to_string())
}

/// A keyword's value as the requests read it: a numpy scalar or array as the Python value or
/// list of its `tolist()`, an `os.PathLike` as its path string.
fn normalized<'py>(v: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let numpy = v
        .get_type()
        .module()
        .is_ok_and(|m| m.to_cow().is_ok_and(|m| m.starts_with("numpy")));
    if numpy && v.hasattr("tolist")? {
        return v.call_method0("tolist");
    }
    if !v.is_instance_of::<PyString>() && v.hasattr("__fspath__")? {
        return v.py().import("os")?.call_method1("fspath", (v,));
    }
    Ok(v.clone())
}

/// The JSON of a plain value, to check its type with [`takes`]; `None` for what JSON does not
/// hold (an int beyond 64 bits, a dict, another object), left to pythonize. A float that is
/// not finite is checked as 0.0: its type is what counts, its value the study's to judge.
fn probe_json(v: &Bound<'_, PyAny>) -> Option<Value> {
    if v.is_none() {
        return Some(Value::Null);
    }
    if let Ok(b) = v.downcast::<PyBool>() {
        return Some(Value::Bool(b.is_true()));
    }
    if v.is_instance_of::<PyInt>() {
        return v
            .extract::<i64>()
            .ok()
            .map(Value::from)
            .or_else(|| v.extract::<u64>().ok().map(Value::from));
    }
    if let Ok(s) = v.downcast::<PyString>() {
        return s.to_cow().ok().map(|s| Value::String(s.into_owned()));
    }
    if v.is_instance_of::<PyFloat>() {
        let x: f64 = v.extract().ok()?;
        return Some(Value::from(if x.is_finite() { x } else { 0.0 }));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let items = v.try_iter().ok()?;
        return items
            .map(|e| e.ok().and_then(|e| probe_json(&normalized(&e).ok()?)))
            .collect::<Option<Vec<_>>>()
            .map(Value::Array);
    }
    None
}

/// The entries of a str given where a list is expected, as the CLI reads its list flags: split
/// at commas (`--methods`, `--lines`), or, with none, at colons (`--band FROM_HZ:TO_HZ`,
/// `--preactuation FROM:TO:COUNT`); each entry trimmed, the empty ones skipped.
fn cli_list(s: &str) -> Vec<&str> {
    let sep = if s.contains(',') { ',' } else { ':' };
    s.split(sep)
        .map(str::trim)
        .filter(|e| !e.is_empty())
        .collect()
}

/// One plain keyword's value, checked against the request's field before serde sees it: a
/// str where the field is a list becomes the CLI's list ([`cli_list`]); a value of the wrong
/// type is a `TypeError` naming the keyword, a negative count a `ValueError` in the CLI's words
/// ([`refusal`]).
fn checked<'py, R: Request>(key: &str, v: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let v = normalized(v)?;
    let Some(j) = probe_json(&v) else {
        return Ok(v);
    };
    let Err(msg) = takes::<R>(key, j.clone()) else {
        return Ok(v);
    };
    if let Value::String(s) = &j {
        let list_expected = [
            "expected a sequence",
            "expected a tuple",
            "expected an array",
        ]
        .iter()
        .any(|e| msg.contains(e));
        if list_expected {
            let entries = cli_list(s);
            if entries.is_empty() {
                return Err(PyValueError::new_err(format!(
                    "{key} is empty (a str here is a comma-separated list, as the CLI's)"
                )));
            }
            let py = v.py();
            let strings = entries.iter().map(|e| Value::String(e.to_string()));
            if takes::<R>(key, Value::Array(strings.collect())).is_ok() {
                return Ok(PyList::new(py, &entries)?.into_any());
            }
            // numbers where they read as numbers (`--lines 3,5,7`, `--band 0.5:1000`)
            let items = PyList::empty(py);
            for e in &entries {
                if let Ok(n) = e.parse::<i64>() {
                    items.append(n)?;
                } else if let Ok(x) = e.parse::<f64>() {
                    items.append(x)?;
                } else {
                    items.append(*e)?;
                }
            }
            return checked::<R>(key, items.as_any());
        }
    }
    Err(refusal(key, &v, &msg))
}

/// The exception of a value the request refuses for `key`, serde's message `msg` in the
/// domain's words: serde's "invalid type" a `TypeError` saying what the keyword takes, a
/// negative integer where a count is expected a `ValueError` with the CLI's words (`--samples
/// -1`), the request's own messages as they are.
fn refusal(key: &str, v: &Bound<'_, PyAny>, msg: &str) -> PyErr {
    let repr = v.repr().map_or_else(|_| "?".into(), |r| r.to_string());
    let kind = v
        .get_type()
        .name()
        .map_or_else(|_| "?".into(), |n| n.to_string());
    if let Some(rest) = msg.strip_prefix("invalid type: ") {
        let (got, expected) = rest.rsplit_once(", expected ").unwrap_or((rest, ""));
        let wants = match expected {
            "a boolean" => "True or False (a bool)".to_string(),
            "a string" | "path string" => "a str".to_string(),
            "usize" | "u64" | "u32" | "u16" | "u8" => "a whole number >= 0 (an int)".to_string(),
            "isize" | "i64" | "i32" | "i16" | "i8" => "a whole number (an int)".to_string(),
            "f64" | "f32" => "a number (an int or a float)".to_string(),
            "a sequence" => "a list".to_string(),
            other => other.to_string(),
        };
        if key == "method" {
            return PyTypeError::new_err(format!(
                "method takes a method name (a str), one of {}; got {kind} {repr}",
                method_names()
            ));
        }
        // a list whose entry is of the wrong type (serde names the entry, not the list)
        let entry = (v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>())
            && !got.starts_with("sequence");
        return PyTypeError::new_err(if entry {
            format!("{key} = {repr}: an entry is not {wants}")
        } else {
            format!("{key} takes {wants}, got {kind} {repr}")
        });
    }
    if msg.starts_with("invalid value: integer `-") {
        return PyValueError::new_err(format!(
            "{key} = {repr}: a negative count: this takes a whole number >= 0"
        ));
    }
    if msg.contains(key) {
        return PyValueError::new_err(msg.to_string());
    }
    PyValueError::new_err(format!("{key} = {repr}: {msg}"))
}

/// The feedforward methods' names, for the messages.
fn method_names() -> String {
    nmp::ff::METHODS
        .iter()
        .map(|i| i.name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// The request of the keyword arguments `kw`: an unknown keyword is a `TypeError`, a value of
/// the wrong type a `TypeError` naming it, a value the request refuses a `ValueError` naming
/// it ([`checked`]), `None` the request's default; a request whose `method` has no default
/// (design, simulate, export) needs one.
fn request<R: Request>(py: Python<'_>, kw: Option<&Bound<'_, PyDict>>) -> PyResult<R> {
    let defaults = default_record::<R>()?;
    let plain = PyDict::new(py);
    let (mut plant, mut traj, mut controller, mut true_plant) = (None, None, None, None);
    for (k, v) in kw.into_iter().flat_map(|d| d.iter()) {
        let key: String = k.extract()?;
        if !defaults.contains_key(&key) {
            let mut keys: Vec<&String> = defaults.keys().collect();
            keys.sort();
            return Err(PyTypeError::new_err(format!(
                "unexpected keyword argument '{key}' (this study takes: {})",
                keys.iter()
                    .map(|k| k.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
        if v.is_none() {
            continue;
        }
        match key.as_str() {
            "plant" => plant = Some(PlantSource::Given(Box::new(plant_arg(&v)?))),
            "true_plant" => true_plant = Some(PlantSource::Given(Box::new(plant_arg(&v)?))),
            "traj" => traj = Some(traj_source(&v)?),
            "controller" => controller = controller_arg(Some(&v))?,
            _ => plain.set_item(k, checked::<R>(&key, &v)?)?,
        }
    }
    // a table run or exported as it is (`ff`) takes no method
    if defaults.get("method") == Some(&Value::String(String::new()))
        && !plain.contains("method")?
        && !plain.contains("ff")?
    {
        return Err(PyTypeError::new_err(format!(
            "method is required: a method name (a str), one of {}",
            method_names()
        )));
    }
    let mut r: R = guarded(|| {
        pythonize::depythonize(plain.as_any()).map_err(|e| {
            // the keyword it came from: the first one refused alone
            let key = plain.iter().find_map(|(k, v)| {
                let one = PyDict::new(py);
                one.set_item(&k, v).ok()?;
                pythonize::depythonize::<R>(one.as_any())
                    .is_err()
                    .then(|| k.to_string())
            });
            let msg = e.to_string();
            PyValueError::new_err(match key {
                Some(k) if !msg.contains(&k) => format!("{k}: {msg}"),
                _ => msg,
            })
        })
    })?;
    if let (Some(p), Some(setup)) = (plant, r.setup_slot()) {
        setup.plant = Some(p);
    }
    if let (Some(t), Some(setup)) = (traj, r.setup_slot()) {
        setup.traj = t;
    }
    if let (Some(c), Some(slot)) = (controller, r.controller_slot()) {
        *slot = Some(c);
    }
    if let (Some(t), Some(slot)) = (true_plant, r.true_plant_slot()) {
        *slot = Some(t);
    }
    Ok(r)
}

/// A record as Python objects: through [`Value`], so that the dict equals the CLI's `--json`
/// (a NaN is `None` there as in the JSON).
fn record<'py, T: serde::Serialize>(py: Python<'py>, report: &T) -> PyResult<Bound<'py, PyAny>> {
    let v = serde_json::to_value(report)
        .map_err(|e| PyRuntimeError::new_err(format!("internal error: {e}")))?;
    pythonize::pythonize(py, &v)
        .map_err(|e| PyRuntimeError::new_err(format!("internal error: {e}")))
}

// ---------------------------------------------------------------------------------------------
// design and simulate

/// Designs a feedforward ([`DesignRequest`]'s keys: `plant`, `method`, `ts`, `traj`,
/// `preactuation`, `until`, `max_samples` and the limits); returns a dict: `t`, `u`,
/// `y_nominal` (float64 arrays of one length: the input table from `t[0]`, held for one sample
/// each, and the design model's output at the same samples), `u_final` (held after the
/// table), `k0` (index of the first sample), `method`, `ts` and `diagnostics`
/// (`frame_samples`, `preactuation_time`, `preview_samples`, `lifted_condition_number`,
/// `lifted_condition_number_balanced`, `shift`, `notes`).
#[pyfunction]
#[pyo3(signature = (**kwargs))]
fn design<'py>(
    py: Python<'py>,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let Design(req) = request(py, kwargs)?;
    let ff = detached(py, move || Ok(req.run()?.ff))?;
    let d = PyDict::new(py);
    let t: Vec<f64> = (0..ff.u().len()).map(|i| ff.time(i)).collect();
    d.set_item("t", array(py, t))?;
    d.set_item("u", PyArray1::from_slice(py, ff.u()))?;
    d.set_item("y_nominal", PyArray1::from_slice(py, ff.y_nominal()))?;
    d.set_item("u_final", ff.u_final())?;
    d.set_item("k0", ff.k0())?;
    d.set_item("method", ff.method().name())?;
    d.set_item("ts", ff.ts())?;
    let g = PyDict::new(py);
    g.set_item("frame_samples", ff.frame_samples())?;
    g.set_item("preactuation_time", ff.preactuation_time())?;
    g.set_item("preview_samples", ff.preview_samples())?;
    g.set_item("lifted_condition_number", ff.lifted_condition_number())?;
    g.set_item(
        "lifted_condition_number_balanced",
        ff.lifted_condition_number_balanced(),
    )?;
    g.set_item("shift", ff.shift())?;
    g.set_item("notes", ff.notes().to_vec())?;
    d.set_item("diagnostics", g)?;
    Ok(d)
}

/// A design made ready for a C controller ([`ExportRequest`]'s keys: the design's and
/// `controller`, `phase_margin`); returns a dict: `design` (the record of `design.json`) and
/// `header` (the text of `nmp_design.h`), as `nmp export` writes them.
#[pyfunction]
#[pyo3(signature = (**kwargs))]
fn export<'py>(
    py: Python<'py>,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let Export(req) = request(py, kwargs)?;
    let e = detached(py, move || req.run())?;
    let d = PyDict::new(py);
    d.set_item("design", record(py, &e.record)?)?;
    d.set_item("header", e.header)?;
    Ok(d)
}

/// Designs and simulates the 2-DOF loop ([`SimulateRequest`]'s keys); returns a dict:
/// `metrics` (the record of `nmp simulate --json`), `trace` (float64 arrays at the samples:
/// `t`, `r`, `y`, `y_nominal`, `u_ff`, `u_fb`, `u`, `error`) and `intersample` (`t`, `r`, `y`,
/// `error` on the fine grid).
#[pyfunction]
#[pyo3(signature = (**kwargs))]
fn simulate<'py>(
    py: Python<'py>,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut req: SimulateRequest = request(py, kwargs)?;
    req.keep_trace = true;
    let run = detached(py, move || req.run())?;
    let tr = run
        .trace
        .as_ref()
        .ok_or_else(|| PyRuntimeError::new_err("internal error: the trace was not kept"))?;
    let d = PyDict::new(py);
    d.set_item("metrics", record(py, &run.report)?)?;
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

/// A study's record: the keyword arguments parsed into its request ([`request`]), the study
/// run in a worker thread that gives way to Ctrl-C ([`interruptible`]), its record as a dict
/// (the CLI's `nmp NAME --json`).
fn study<'py, S: Study>(
    py: Python<'py>,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let req: S = request(py, kwargs)?;
    let report = interruptible(py, move || req.report())?;
    record(py, &report)
}

/// The names of the studies ([`nmp::for_each_study!`]), in its order.
fn study_names() -> Vec<&'static str> {
    macro_rules! names {
        ($($name:ident => $t:ty),* $(,)?) => {
            vec![$(<$t as Study>::NAME),*]
        };
    }
    nmp::for_each_study!(names)
}

/// The `ValueError` of a name that is no study's, with the names there are.
fn no_study(name: &str, names: &[&str]) -> PyErr {
    PyValueError::new_err(format!(
        "no study '{name}' (the studies: {})",
        names.join(", ")
    ))
}

/// The record of the study `name` (`"compare"`, `"robust"`, any of [`nmp::for_each_study!`])
/// with the keys of its request as keyword arguments: the CLI's `nmp NAME --json`, as a dict.
/// A name that is no study's is a `ValueError` naming the studies.
#[pyfunction]
#[pyo3(signature = (name, /, **kwargs))]
fn run_study<'py>(
    py: Python<'py>,
    name: &str,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    macro_rules! dispatch {
        ($($name:ident => $t:ty),* $(,)?) => {
            $(if name == <$t as Study>::NAME {
                return study::<$t>(py, kwargs);
            })*
        };
    }
    nmp::for_each_study!(dispatch);
    Err(no_study(name, &study_names()))
}

/// The keys and default values of a study's request (a name of [`nmp::for_each_study!`], or
/// `"design"` or `"export"`), as a dict: the one place the defaults are written; the package's
/// tests check its signatures against it.
#[pyfunction]
fn request_defaults<'py>(py: Python<'py>, study: &str) -> PyResult<Bound<'py, PyAny>> {
    match study {
        "design" => return record(py, &Design::default()),
        "export" => return record(py, &Export::default()),
        _ => {}
    }
    macro_rules! defaults {
        ($($name:ident => $t:ty),* $(,)?) => {
            $(if study == <$t as Study>::NAME {
                return record(py, &<$t>::default());
            })*
        };
    }
    nmp::for_each_study!(defaults);
    let mut names = vec!["design", "export"];
    names.extend(study_names());
    Err(no_study(study, &names))
}

/// On the machine: the next feedforward from the one that ran (`ff`, the CSV of `nmp design
/// --out`) and the measured trial (`trial`, a CSV with `t` and `error` or `y`), on the model's
/// loop ([`LearnRequest::next`]); returns a dict: `t`, `u`, `y_nominal` (float64 arrays: the
/// next feedforward on the trial's samples) and `report` (the record of `nmp learn --ff
/// --trial --json`).
#[pyfunction]
#[pyo3(signature = (**kwargs))]
fn learn_from_trial<'py>(
    py: Python<'py>,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let req: LearnRequest = request(py, kwargs)?;
    let (next, report) = interruptible(py, move || req.next())?;
    let d = PyDict::new(py);
    let rows: Vec<[f64; 3]> = next.table.rows().collect();
    d.set_item("t", array(py, rows.iter().map(|r| r[0]).collect()))?;
    d.set_item("u", array(py, rows.iter().map(|r| r[1]).collect()))?;
    d.set_item("y_nominal", array(py, rows.iter().map(|r| r[2]).collect()))?;
    d.set_item("report", record(py, &report)?)?;
    Ok(d)
}

/// A model fitted to a measured FRF ([`FitRequest`]'s keys; the CLI's `nmp fit --json`, as a
/// dict). With `out`, the model is also written there as a plant file, the one `nmp fit --out`
/// writes ([`nmp::ident::Fit::plant_toml`], checked to load as a plant), atomically: a
/// path that cannot be written is a `ValueError` and leaves nothing.
#[pyfunction]
#[pyo3(signature = (*, out = None, **kwargs))]
fn fit<'py>(
    py: Python<'py>,
    out: Option<std::path::PathBuf>,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let req: FitRequest = request(py, kwargs)?;
    // `auto` tries 1 to max_order poles; the library refuses 0 too (FitOptions::check), in the
    // words of its settings: this message, which the tests hold, names the keyword first
    if req.max_order < 1 {
        return Err(PyValueError::new_err(format!(
            "max_order must be >= 1 (order='auto' tries 1 to max_order poles besides the integrators), got {}",
            req.max_order
        )));
    }
    // a path that cannot take the file is refused before the fit's time is spent
    if let Some(path) = &out {
        file_target(path)?;
    }
    let write = out.is_some();
    let (report, toml) = interruptible(py, move || {
        let study = req.run()?;
        // the description `nmp fit --out` gives the file
        let toml = write.then(|| {
            study.fit.plant_toml(
                &study.name,
                &format!(
                    "fitted to {} lines, median relative error {}",
                    study.data.hz.len(),
                    nmp::fmt::ratio(study.fit.fit.median_relative_error)
                ),
                &study.input,
                &study.output,
            )
        });
        Ok((study.report, toml))
    })?;
    if let (Some(path), Some(text)) = (&out, &toml) {
        guarded(|| {
            nmp::plants::from_toml_str(text, &path.display().to_string())
                .map_err(|e| py_err(e.into()))
        })?;
        write_atomic(path, text.as_bytes())?;
    }
    record(py, &report)
}

/// The directory and the file name of a file to write at `path`: a `ValueError` where the
/// directory does not exist or `path` is one (the CLI's words).
fn file_target(path: &std::path::Path) -> PyResult<(std::path::PathBuf, std::ffi::OsString)> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    if !dir.is_dir() {
        return Err(PyValueError::new_err(format!(
            "cannot write '{}': directory '{}' does not exist",
            path.display(),
            dir.display()
        )));
    }
    if path.is_dir() {
        return Err(PyValueError::new_err(format!(
            "cannot write '{}': it is a directory",
            path.display()
        )));
    }
    let name = path
        .file_name()
        .ok_or_else(|| PyValueError::new_err(format!("'{}' is not a file path", path.display())))?;
    Ok((dir, name.to_os_string()))
}

/// Writes `contents` to `path` as one step, as the CLI's `--out` does: into a temporary file in
/// the same directory, then renamed over `path`. A directory that does not exist or a failed
/// write is a `ValueError` with the path and the reason, and leaves neither file.
fn write_atomic(path: &std::path::Path, contents: &[u8]) -> PyResult<()> {
    use std::io::Write;
    let (dir, name) = file_target(path)?;
    let tmp = dir.join(format!(
        ".{}.{}.tmp",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(contents)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(PyValueError::new_err(format!(
            "cannot write '{}': {e}",
            path.display()
        )));
    }
    Ok(())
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
    m.add("DEFAULT_MAX_SECONDS", nmp::robust::DEFAULT_MAX_SECONDS)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add(
        "SWEEP_METHODS",
        nmp::study::request::SWEEP_METHODS
            .map(|m| m.name())
            .to_vec(),
    )?;
    m.add(
        "ROBUST_METHODS",
        nmp::robust::DEFAULT_METHODS.map(|m| m.name()).to_vec(),
    )?;
    m.add_class::<Plant>()?;
    m.add_class::<Reference>()?;
    m.add_function(wrap_pyfunction!(design, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(export, m)?)?;
    m.add_function(wrap_pyfunction!(fit, m)?)?;
    m.add_function(wrap_pyfunction!(learn_from_trial, m)?)?;
    m.add_function(wrap_pyfunction!(run_study, m)?)?;
    m.add_function(wrap_pyfunction!(methods, m)?)?;
    m.add_function(wrap_pyfunction!(request_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(plants, m)?)?;
    m.add_function(wrap_pyfunction!(_panic_for_tests, m)?)?;
    // each study also under its own name, `run_study` bound to it (`_nmp.compare(**kw)` is
    // `run_study("compare", **kw)`), but for those whose function above returns more than the
    // record (`simulate`'s trace, `fit`'s `out`)
    let partial = m.py().import("functools")?.getattr("partial")?;
    let run = m.getattr("run_study")?;
    for name in study_names() {
        if !m.hasattr(name)? {
            m.add(name, partial.call1((&run, name))?)?;
        }
    }
    Ok(())
}
