//! The pyo3 bindings: the only place that knows about Python.
//!
//! Every wrapper validates dtype (by its signature: pyo3 names the argument on a
//! mismatch), shape and contiguity, converts kernel errors into Python exceptions, and
//! releases the GIL around loops that take more than a few microseconds.
//!
//! Every entry also
//! - converts its integer arguments itself ([`int_arg`]): an out-of-range value (negative,
//!   above int64 / uint64, NumPy unsigned values that would wrap) is a `ValueError` naming
//!   the argument and its range, never a silent wrap nor a bare `OverflowError`;
//! - checks what it is about to allocate against [`crate::limits`] before allocating it;
//! - runs its body under [`guard`], so that a Rust panic (a bug) reaches Python as a
//!   `RuntimeError` instead of pyo3's `PanicException` (a `BaseException` that
//!   `except Exception` misses).

use numpy::ndarray::{
    arr0, Array2, ArrayD, ArrayView1, ArrayView2, Dimension, IntoDimension, Ix2, IxDyn,
};
use numpy::npyffi::NPY_ARRAY_WRITEABLE;
use numpy::{
    Element, PyArray, PyArray0, PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyReadonlyArray,
    PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArrayDyn, PyUntypedArrayMethods,
};
use std::panic::{catch_unwind, AssertUnwindSafe};

use pyo3::exceptions::{
    PyFileNotFoundError, PyMemoryError, PyOSError, PyOverflowError, PyRuntimeError, PyTypeError,
    PyValueError,
};
use pyo3::prelude::*;
use pyo3::types::{PyFloat, PyInt, PyTuple};

use crate::buffer::{ReplayStorage, Rows, RowsMut, Selector};
use crate::error::CoreError;
use crate::features::{self, Layout, Normalizer, TaskIds, TaskShape};
use crate::limits::{self, check_bytes, try_vec, MAX_DIM};
use crate::mlp::{self, Activation, Dense};
use crate::normalize::RunningMeanStd;
use crate::rewards::{self, RewardKind};
use crate::schedules::{Bernoulli, ForgettingCurve};

impl From<CoreError> for PyErr {
    fn from(e: CoreError) -> PyErr {
        match e {
            CoreError::Value(m) => PyValueError::new_err(m),
            CoreError::Type(m) => PyTypeError::new_err(m),
            CoreError::Memory(m) => PyMemoryError::new_err(m),
            CoreError::Io {
                message,
                not_found: true,
            } => PyFileNotFoundError::new_err(message),
            CoreError::Io { message, .. } => PyOSError::new_err(message),
        }
    }
}

/// Work (in elements) above which a wrapper releases the GIL.
const RELEASE_GIL_ABOVE: usize = 16_384;

/// Runs an entry's body; a Rust panic (always a bug: bad input is an error, never a panic)
/// becomes a `RuntimeError` naming it instead of crossing into Python as `PanicException`.
fn guard<R>(body: impl FnOnce() -> PyResult<R>) -> PyResult<R> {
    match catch_unwind(AssertUnwindSafe(body)) {
        Ok(result) => result,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_string());
            Err(PyRuntimeError::new_err(format!(
                "internal error in dtail's Rust core (a bug, please report it): {what}"
            )))
        }
    }
}

/// The int `obj` (a Python int or anything with `__index__`, e.g. a NumPy integer) when it
/// lies in `[lo, hi]`; else a `ValueError` naming `name` and the range (`TypeError` when it
/// is no integer at all). `range` describes the range in the message, e.g. "int64".
fn int_arg(obj: &Bound<'_, PyAny>, name: &str, lo: i128, hi: i128, range: &str) -> PyResult<i128> {
    let type_error = || {
        PyTypeError::new_err(format!(
            "{name} must be an int, got {}",
            obj.get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_else(|_| "an object".to_string())
        ))
    };
    if obj.is_instance_of::<PyFloat>() {
        return Err(type_error());
    }
    let value = match obj.extract::<i128>() {
        Ok(v) => Some(v),
        Err(e) if e.is_instance_of::<PyOverflowError>(obj.py()) => None,
        Err(_) => return Err(type_error()),
    };
    match value {
        Some(v) if (lo..=hi).contains(&v) => Ok(v),
        _ => {
            let shown = obj
                .str()
                .map(|s| s.to_string())
                .unwrap_or_else(|_| "?".to_string());
            Err(PyValueError::new_err(format!(
                "{name} must be an integer in [{lo}, {hi}] ({range}), got {shown}"
            )))
        }
    }
}

/// An int64 argument.
fn i64_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<i64> {
    let v = int_arg(obj, name, i64::MIN.into(), i64::MAX.into(), "int64")?;
    Ok(v as i64)
}

/// An optional int64 argument.
fn opt_i64_arg(obj: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<Option<i64>> {
    match obj {
        Some(o) if !o.is_none() => Ok(Some(i64_arg(o, name)?)),
        _ => Ok(None),
    }
}

/// A uint64 argument (seeds, generator words, counters).
fn u64_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<u64> {
    let v = int_arg(obj, name, 0, u64::MAX.into(), "uint64")?;
    Ok(v as u64)
}

/// A dimension in `[1, MAX_DIM]`.
fn dim_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<usize> {
    let v = int_arg(obj, name, 1, MAX_DIM as i128, "dtail's MAX_DIM")?;
    Ok(v as usize)
}

/// A positive count (a batch size), as u128 so that the limit check sees its true value.
fn count_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<u128> {
    match int_arg(obj, name, i128::MIN, i128::MAX, "int") {
        Ok(v) if v <= 0 => Err(PyValueError::new_err(format!(
            "{name} must be positive, got {v}"
        ))),
        Ok(v) => Ok(v as u128),
        Err(e) if e.is_instance_of::<PyValueError>(obj.py()) => {
            // beyond ±2^127: far negative or far above any limit
            let shown = obj.str().map(|s| s.to_string()).unwrap_or_default();
            if obj.lt(0).unwrap_or(false) {
                Err(PyValueError::new_err(format!(
                    "{name} must be positive, got {shown}"
                )))
            } else {
                Err(PyValueError::new_err(format!(
                    "{name} {shown} is above {}",
                    limits::limit_text()
                )))
            }
        }
        Err(e) => Err(e),
    }
}

/// The generator state: a sequence of four uint64 words.
fn rng_state_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<[u64; 4]> {
    let items: Vec<Bound<'_, PyAny>> = obj.extract().map_err(|_| {
        PyTypeError::new_err(format!("{name} must be a sequence of four uint64 ints"))
    })?;
    if items.len() != 4 {
        return Err(PyValueError::new_err(format!(
            "{name} must hold four uint64 ints, got {}",
            items.len()
        )));
    }
    let mut out = [0u64; 4];
    for (k, item) in items.iter().enumerate() {
        out[k] = u64_arg(item, &format!("{name}[{k}]"))?;
    }
    Ok(out)
}

/// Checks that `elems` float32 / int64 values fit the per-call limit (`what` names the
/// argument that sizes them).
fn check_elems(what: &str, elems: usize, elem_bytes: usize) -> PyResult<()> {
    check_bytes(what, elems as u128, elem_bytes as u128)?;
    Ok(())
}

fn contiguous<'a, T: Element, D: numpy::ndarray::Dimension>(
    a: &'a PyReadonlyArray<'_, T, D>,
    name: &str,
) -> PyResult<&'a [T]> {
    a.as_slice()
        .map_err(|_| PyValueError::new_err(format!("{name} must be a C-contiguous array")))
}

fn expect_shape(name: &str, got: &[usize], want: &[usize]) -> PyResult<()> {
    if got != want {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape {want:?}, got {got:?}"
        )));
    }
    Ok(())
}

fn read_only<T, D>(a: &Bound<'_, numpy::PyArray<T, D>>) {
    // SAFETY: `a` is a live array we just created; clearing a flag bit is always allowed.
    unsafe {
        (*a.as_array_ptr()).flags &= !NPY_ARRAY_WRITEABLE;
    }
}

// ---------------------------------------------------------------------------------------
// Replay buffer

/// Fixed-capacity ring buffer of transitions (see `dtail.data.ReplayBuffer`).
#[pyclass(name = "ReplayBuffer", module = "dtail._rust")]
pub struct PyReplayBuffer {
    inner: ReplayStorage,
}

type Sample<'py> = Bound<'py, PyTuple>;

fn column<T: Element + Copy>(
    a: &Bound<'_, numpy::PyArray1<T>>,
    name: &str,
    n: usize,
) -> PyResult<Vec<T>> {
    let ro = a
        .try_readonly()
        .map_err(|_| PyValueError::new_err(format!("{name} is mutably borrowed")))?;
    if ro.len() != n {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape ({n},) to match obs, got ({},)",
            ro.len()
        )));
    }
    Ok(contiguous(&ro, name)?.to_vec())
}

/// A float32 column of `n` values from a (n,) float32 array or one number for every row.
fn f32_column(obj: &Bound<'_, PyAny>, name: &str, n: usize) -> PyResult<Vec<f32>> {
    if obj.is_instance_of::<PyFloat>() || obj.is_instance_of::<PyInt>() {
        let v = obj.extract::<f32>().map_err(|_| {
            // an int beyond the float range: a ValueError naming the column, no OverflowError
            PyValueError::new_err(format!(
                "{name} must be a number within the float range, got an int of {} bits",
                obj.call_method0("bit_length")
                    .and_then(|b| b.extract::<u64>())
                    .unwrap_or(0)
            ))
        })?;
        return Ok(vec![v; n]);
    }
    if let Ok(a) = obj.cast::<PyArray1<f32>>() {
        return column(a, name, n);
    }
    match obj.extract::<f32>() {
        Ok(v) if !obj.hasattr("shape")? || obj.getattr("ndim")?.extract::<usize>()? == 0 => {
            Ok(vec![v; n])
        }
        _ => Err(PyTypeError::new_err(format!(
            "{name} must be a float32 array of shape ({n},) or a number"
        ))),
    }
}

/// An int64 column of `n` values from a (n,) int64 array or one int for every row.
fn i64_column(obj: &Bound<'_, PyAny>, name: &str, n: usize) -> PyResult<Vec<i64>> {
    if obj.is_instance_of::<PyInt>() {
        return Ok(vec![i64_arg(obj, name)?; n]);
    }
    if let Ok(a) = obj.cast::<PyArray1<i64>>() {
        return column(a, name, n);
    }
    let scalar = !obj.hasattr("shape")? || obj.getattr("ndim")?.extract::<usize>()? == 0;
    if scalar && !obj.is_instance_of::<PyFloat>() && obj.hasattr("__index__")? {
        // a NumPy integer scalar: range-checked (np.uint64(2**64 - 1) is no -1)
        return Ok(vec![i64_arg(obj, name)?; n]);
    }
    Err(PyTypeError::new_err(format!(
        "{name} must be an int64 array of shape ({n},) or an int"
    )))
}

/// Rows of a (n, width) array or of a single (width,) row.
fn rows_of(name: &str, shape: &[usize], width: usize) -> PyResult<usize> {
    match shape {
        [w] if *w == width => Ok(1),
        [n, w] if *w == width => Ok(*n),
        _ => Err(PyValueError::new_err(format!(
            "{name} must have shape (n, {width}) or ({width},), got {shape:?}"
        ))),
    }
}

impl PyReplayBuffer {
    /// `add`'s body (run under `guard`).
    #[allow(clippy::too_many_arguments)]
    fn add_rows(
        &mut self,
        obs: PyReadonlyArrayDyn<'_, f32>,
        act: PyReadonlyArrayDyn<'_, f32>,
        rew: &Bound<'_, PyAny>,
        next_obs: PyReadonlyArrayDyn<'_, f32>,
        done: &Bound<'_, PyAny>,
        episode: &Bound<'_, PyAny>,
        t: &Bound<'_, PyAny>,
        task: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let (od, ad) = (self.inner.obs_dim(), self.inner.act_dim());
        let n = rows_of("obs", obs.shape(), od)?;
        let want = |name: &str, shape: &[usize], w: usize| -> PyResult<()> {
            let m = rows_of(name, shape, w)?;
            if m != n {
                return Err(PyValueError::new_err(format!(
                    "{name} has {m} rows but obs has {n}"
                )));
            }
            Ok(())
        };
        want("act", act.shape(), ad)?;
        want("next_obs", next_obs.shape(), od)?;
        let (rew_v, done_v) = (f32_column(rew, "rew", n)?, f32_column(done, "done", n)?);
        let (ep_v, t_v, task_v) = (
            i64_column(episode, "episode", n)?,
            i64_column(t, "t", n)?,
            i64_column(task, "task", n)?,
        );
        let rows = Rows {
            obs: contiguous(&obs, "obs")?,
            act: contiguous(&act, "act")?,
            rew: &rew_v,
            next_obs: contiguous(&next_obs, "next_obs")?,
            done: &done_v,
            episode: &ep_v,
            t: &t_v,
            task: &task_v,
        };
        Ok(self.inner.add(&rows)?)
    }

    /// A checked batch size: positive, and a sample of that many rows fits the limit.
    fn batch_size(&self, obj: &Bound<'_, PyAny>) -> PyResult<usize> {
        let n = count_arg(obj, "batch_size")?;
        self.inner.check_batch_size(n)?;
        Ok(n as usize)
    }

    fn sample_with<'py>(
        &mut self,
        py: Python<'py>,
        n: usize,
        selector: Selector,
    ) -> PyResult<Sample<'py>> {
        let (od, ad) = (self.inner.obs_dim(), self.inner.act_dim());
        let idx = self.inner.sample_indices(n, selector)?;
        // SAFETY: the arrays are freshly allocated, C-contiguous and fully written by
        // `gather` before Python can see them.
        unsafe {
            let obs = PyArray2::<f32>::new(py, [n, od], false);
            let act = PyArray2::<f32>::new(py, [n, ad], false);
            let rew = PyArray1::<f32>::new(py, [n], false);
            let next_obs = PyArray2::<f32>::new(py, [n, od], false);
            let done = PyArray1::<f32>::new(py, [n], false);
            let episode = PyArray1::<i64>::new(py, [n], false);
            let t = PyArray1::<i64>::new(py, [n], false);
            let task = PyArray1::<i64>::new(py, [n], false);
            {
                let mut out = RowsMut {
                    obs: obs
                        .as_slice_mut()
                        .map_err(|_| PyValueError::new_err("alloc"))?,
                    act: act
                        .as_slice_mut()
                        .map_err(|_| PyValueError::new_err("alloc"))?,
                    rew: rew
                        .as_slice_mut()
                        .map_err(|_| PyValueError::new_err("alloc"))?,
                    next_obs: next_obs
                        .as_slice_mut()
                        .map_err(|_| PyValueError::new_err("alloc"))?,
                    done: done
                        .as_slice_mut()
                        .map_err(|_| PyValueError::new_err("alloc"))?,
                    episode: episode
                        .as_slice_mut()
                        .map_err(|_| PyValueError::new_err("alloc"))?,
                    t: t.as_slice_mut()
                        .map_err(|_| PyValueError::new_err("alloc"))?,
                    task: task
                        .as_slice_mut()
                        .map_err(|_| PyValueError::new_err("alloc"))?,
                };
                let inner = &self.inner;
                if n * (2 * od + ad) > RELEASE_GIL_ABOVE {
                    py.detach(|| inner.gather(&idx, &mut out))?;
                } else {
                    inner.gather(&idx, &mut out)?;
                }
            }
            PyTuple::new(
                py,
                [
                    obs.into_any(),
                    act.into_any(),
                    rew.into_any(),
                    next_obs.into_any(),
                    done.into_any(),
                    episode.into_any(),
                    t.into_any(),
                    task.into_any(),
                ],
            )
        }
    }
}

#[pymethods]
impl PyReplayBuffer {
    #[new]
    #[pyo3(signature = (capacity, obs_dim, act_dim, seed))]
    fn new(
        capacity: &Bound<'_, PyAny>,
        obs_dim: &Bound<'_, PyAny>,
        act_dim: &Bound<'_, PyAny>,
        seed: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        guard(|| {
            let positive = |name: &str, v: &Bound<'_, PyAny>| -> PyResult<usize> {
                let n = count_arg(v, name)?;
                Ok(usize::try_from(n).unwrap_or(usize::MAX))
            };
            let capacity = positive("capacity", capacity)?;
            let (obs_dim, act_dim) = (positive("obs_dim", obs_dim)?, positive("act_dim", act_dim)?);
            Ok(PyReplayBuffer {
                inner: ReplayStorage::new(capacity, obs_dim, act_dim, u64_arg(seed, "seed")?)?,
            })
        })
    }

    #[getter]
    fn capacity(&self) -> usize {
        self.inner.capacity()
    }
    #[getter]
    fn obs_dim(&self) -> usize {
        self.inner.obs_dim()
    }
    #[getter]
    fn act_dim(&self) -> usize {
        self.inner.act_dim()
    }
    #[getter]
    fn pos(&self) -> usize {
        self.inner.pos()
    }
    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// The ids of the tasks stored, sorted.
    fn tasks(&mut self) -> PyResult<Vec<i64>> {
        guard(|| Ok(self.inner.tasks()))
    }

    #[getter]
    fn rng_state(&self) -> [u64; 4] {
        self.inner.rng_state()
    }
    #[setter]
    fn set_rng_state(&mut self, state: &Bound<'_, PyAny>) -> PyResult<()> {
        guard(|| {
            let state = rng_state_arg(state, "rng_state")?;
            Ok(self.inner.set_rng_state(state)?)
        })
    }

    /// Appends n rows. `obs`, `act`, `next_obs`: float32 (n, dim) or one (dim,) row;
    /// `rew`, `done`: float32 (n,) or a number; `episode`, `t`, `task`: int64 (n,) or an int.
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (obs, act, rew, next_obs, done, episode, t, task))]
    fn add(
        &mut self,
        obs: PyReadonlyArrayDyn<'_, f32>,
        act: PyReadonlyArrayDyn<'_, f32>,
        rew: &Bound<'_, PyAny>,
        next_obs: PyReadonlyArrayDyn<'_, f32>,
        done: &Bound<'_, PyAny>,
        episode: &Bound<'_, PyAny>,
        t: &Bound<'_, PyAny>,
        task: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        guard(|| self.add_rows(obs, act, rew, next_obs, done, episode, t, task))
    }

    /// Samples `batch_size` rows, of one task when `task` is given. Returns the tuple
    /// (obs, act, rew, next_obs, done, episode, t, task).
    #[pyo3(signature = (batch_size, task=None))]
    fn sample<'py>(
        &mut self,
        py: Python<'py>,
        batch_size: &Bound<'py, PyAny>,
        task: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Sample<'py>> {
        guard(|| {
            let n = self.batch_size(batch_size)?;
            let selector = match opt_i64_arg(task, "task")? {
                None => Selector::All,
                Some(k) => Selector::Task(k),
            };
            self.sample_with(py, n, selector)
        })
    }

    /// Samples `batch_size` rows whose step index is `t` (the nearest stored one when
    /// there is none), of one task when `task` is given.
    #[pyo3(signature = (batch_size, t, task=None))]
    fn sample_aligned<'py>(
        &mut self,
        py: Python<'py>,
        batch_size: &Bound<'py, PyAny>,
        t: &Bound<'py, PyAny>,
        task: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Sample<'py>> {
        guard(|| {
            let n = self.batch_size(batch_size)?;
            let t = i64_arg(t, "t")?;
            let task = opt_i64_arg(task, "task")?;
            self.sample_with(py, n, Selector::Aligned { t, task })
        })
    }

    /// A read-only zero-copy view of the stored rows of `field`, in storage order
    /// (strided: rows are records holding every field).
    fn view<'py>(slf: Bound<'py, Self>, field: &str) -> PyResult<Bound<'py, PyAny>> {
        guard(|| {
            use numpy::ndarray::ShapeBuilder;
            let this = slf.borrow();
            let len = this.inner.len();
            let l = this.inner.field_layout(field)?;
            let container = slf.clone().into_any();
            let shape_err = |e: numpy::ndarray::ShapeError| PyValueError::new_err(e.to_string());
            let two_d = matches!(field, "obs" | "act" | "next_obs");
            let out = if l.is_int {
                let data = &this.inner.ints()[l.offset..];
                let view = ArrayView1::from_shape((len,).strides((l.row_stride,)), data)
                    .map_err(shape_err)?;
                // SAFETY: the storage is allocated once and never reallocated, and the view
                // keeps the buffer object (its owner) alive.
                let arr = unsafe { PyArray1::borrow_from_array(&view, container) };
                read_only(&arr);
                arr.into_any()
            } else if two_d {
                let data = &this.inner.floats()[l.offset..];
                let view = ArrayView2::from_shape((len, l.width).strides((l.row_stride, 1)), data)
                    .map_err(shape_err)?;
                // SAFETY: as above.
                let arr = unsafe { PyArray2::borrow_from_array(&view, container) };
                read_only(&arr);
                arr.into_any()
            } else {
                let data = &this.inner.floats()[l.offset..];
                let view = ArrayView1::from_shape((len,).strides((l.row_stride,)), data)
                    .map_err(shape_err)?;
                // SAFETY: as above.
                let arr = unsafe { PyArray1::borrow_from_array(&view, container) };
                read_only(&arr);
                arr.into_any()
            };
            Ok(out)
        })
    }

    /// Writes the buffer to `path` atomically.
    fn save(&self, py: Python<'_>, path: &str) -> PyResult<()> {
        guard(|| {
            let inner = &self.inner;
            Ok(py.detach(|| inner.save(path))?)
        })
    }

    /// Reads a buffer written by `save`.
    #[staticmethod]
    fn load(py: Python<'_>, path: &str) -> PyResult<Self> {
        guard(|| {
            let inner = py.detach(|| ReplayStorage::load(path))?;
            Ok(PyReplayBuffer { inner })
        })
    }
}

// ---------------------------------------------------------------------------------------
// GAE, rewards, losses

/// Advantages and returns over a `(T, n_envs)` rollout, as SB3 computes them.
#[pyfunction]
#[pyo3(signature = (rewards, values, episode_starts, last_values, last_dones, gamma, gae_lambda))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn gae<'py>(
    py: Python<'py>,
    rewards: PyReadonlyArray2<'py, f32>,
    values: PyReadonlyArray2<'py, f32>,
    episode_starts: PyReadonlyArray2<'py, f32>,
    last_values: PyReadonlyArray1<'py, f32>,
    last_dones: PyReadonlyArray1<'py, f32>,
    gamma: f64,
    gae_lambda: f64,
) -> PyResult<(Bound<'py, PyArray2<f32>>, Bound<'py, PyArray2<f32>>)> {
    guard(|| {
        let shape = [rewards.shape()[0], rewards.shape()[1]];
        let (n_steps, n_envs) = (shape[0], shape[1]);
        expect_shape("values", values.shape(), &shape)?;
        expect_shape("episode_starts", episode_starts.shape(), &shape)?;
        expect_shape("last_values", last_values.shape(), &[n_envs])?;
        expect_shape("last_dones", last_dones.shape(), &[n_envs])?;
        let (r, v, s) = (
            contiguous(&rewards, "rewards")?,
            contiguous(&values, "values")?,
            contiguous(&episode_starts, "episode_starts")?,
        );
        let (lv, ld) = (
            contiguous(&last_values, "last_values")?,
            contiguous(&last_dones, "last_dones")?,
        );
        let what = format!("rewards of shape ({n_steps}, {n_envs}) (advantages and returns)");
        check_elems(&what, n_steps * n_envs, 2 * 4)?;
        let mut adv = try_vec(&what, n_steps * n_envs, 0.0f32)?;
        let mut ret = try_vec(&what, n_steps * n_envs, 0.0f32)?;
        let run = |adv: &mut [f32], ret: &mut [f32]| {
            crate::gae::gae(
                r, v, s, lv, ld, n_steps, n_envs, gamma, gae_lambda, adv, ret,
            )
        };
        if n_steps * n_envs > RELEASE_GIL_ABOVE {
            py.detach(|| run(&mut adv, &mut ret))?;
        } else {
            run(&mut adv, &mut ret)?;
        }
        let to_arr = |v: Vec<f32>| -> PyResult<Bound<'py, PyArray2<f32>>> {
            let a = Array2::from_shape_vec((n_steps, n_envs), v)
                .map_err(|e| PyValueError::new_err(e.to_string()))?;
            Ok(PyArray2::from_owned_array(py, a))
        };
        Ok((to_arr(adv)?, to_arr(ret)?))
    })
}

/// Learner rewards from discriminator logits: `"gail"` softplus(ℓ), `"airl"` ℓ.
#[pyfunction]
#[pyo3(signature = (logits, kind))]
fn rewards_from_logits<'py>(
    py: Python<'py>,
    logits: PyReadonlyArrayDyn<'py, f32>,
    kind: &str,
) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    guard(|| {
        let kind = RewardKind::parse(kind)?;
        let x = contiguous(&logits, "logits")?;
        let mut out = try_vec(
            &format!("logits of {} values (the rewards)", x.len()),
            x.len(),
            0.0f32,
        )?;
        rewards::from_logits(x, kind, &mut out)?;
        let a = ArrayD::from_shape_vec(IxDyn(logits.shape()), out)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(PyArrayDyn::from_owned_array(py, a))
    })
}

fn rows_2d(a: &PyReadonlyArray2<'_, f32>) -> (usize, usize) {
    (a.shape()[0], a.shape()[1])
}

/// A loss value (0-d array) and its gradient.
type LossAndGrad<'py, D = Ix2> = (Bound<'py, PyArray0<f32>>, Bound<'py, PyArray<f32, D>>);

/// Runs a loss `kernel` on a fresh, uninitialized gradient array of `shape`. Every kernel
/// of `crate::losses` writes its whole gradient buffer, so the array is fully written
/// before Python can see it; on an error it is dropped unseen.
fn loss_and_grad<'py, D: Dimension>(
    py: Python<'py>,
    shape: impl IntoDimension<Dim = D>,
    kernel: impl FnOnce(&mut [f32]) -> Result<f32, CoreError>,
) -> PyResult<LossAndGrad<'py, D>> {
    let shape = shape.into_dimension();
    let elems = shape
        .slice()
        .iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d));
    check_elems(
        &format!("an input of shape {:?} (the gradient)", shape.slice()),
        elems.unwrap_or(usize::MAX),
        4,
    )?;
    // SAFETY: C-contiguous and fully written by `kernel` (above) before it is returned.
    let grad = unsafe { PyArray::<f32, D>::new(py, shape, false) };
    // SAFETY: nobody else holds the fresh array.
    let g = unsafe { grad.as_slice_mut() }.map_err(|_| PyValueError::new_err("alloc"))?;
    let loss = kernel(g)?;
    Ok((PyArray0::from_owned_array(py, arr0(loss)), grad))
}

/// Contrastive cosine loss and its gradient with respect to `z`.
#[pyfunction]
#[pyo3(signature = (z, z_other, same_task, eps=1e-8))]
fn contrastive_cosine<'py>(
    py: Python<'py>,
    z: PyReadonlyArray2<'py, f32>,
    z_other: PyReadonlyArray2<'py, f32>,
    same_task: PyReadonlyArray1<'py, bool>,
    eps: f32,
) -> PyResult<LossAndGrad<'py>> {
    guard(|| {
        let (b, d) = rows_2d(&z);
        expect_shape("z_other", z_other.shape(), &[b, d])?;
        expect_shape("same_task", same_task.shape(), &[b])?;
        let (z, z_other) = (contiguous(&z, "z")?, contiguous(&z_other, "z_other")?);
        let same_task = contiguous(&same_task, "same_task")?;
        // the kernel keeps three float32 scalars per row
        check_elems(&format!("z of {b} rows (per-row scalars)"), b, 3 * 4)?;
        loss_and_grad(py, [b, d], |g| {
            crate::losses::contrastive_cosine(z, z_other, same_task, d, eps, g)
        })
    })
}

/// Batch mean of ‖f_a − f_b‖_p and its gradient with respect to `f_a`.
#[pyfunction]
#[pyo3(signature = (f_a, f_b, p=2.0))]
fn feature_distance<'py>(
    py: Python<'py>,
    f_a: PyReadonlyArray2<'py, f32>,
    f_b: PyReadonlyArray2<'py, f32>,
    p: f64,
) -> PyResult<LossAndGrad<'py>> {
    guard(|| {
        let (b, d) = rows_2d(&f_a);
        expect_shape("f_b", f_b.shape(), &[b, d])?;
        let (f_a, f_b) = (contiguous(&f_a, "f_a")?, contiguous(&f_b, "f_b")?);
        loss_and_grad(py, [b, d], |g| {
            crate::losses::feature_distance(f_a, f_b, b, d, p, g)
        })
    })
}

/// Mean BCE-with-logits and its gradient with respect to the logits.
#[pyfunction]
#[pyo3(signature = (logits, targets))]
fn bce_with_logits<'py>(
    py: Python<'py>,
    logits: PyReadonlyArrayDyn<'py, f32>,
    targets: PyReadonlyArrayDyn<'py, f32>,
) -> PyResult<LossAndGrad<'py, IxDyn>> {
    guard(|| {
        expect_shape("targets", targets.shape(), logits.shape())?;
        let (x, y) = (
            contiguous(&logits, "logits")?,
            contiguous(&targets, "targets")?,
        );
        loss_and_grad(py, IxDyn(logits.shape()), |g| {
            crate::losses::bce_with_logits(x, y, g)
        })
    })
}

// ---------------------------------------------------------------------------------------
// Running mean / std

/// Running mean and variance over rows of `dim` values (see `dtail.data.RunningMeanStd`).
#[pyclass(name = "RunningMeanStd", module = "dtail._rust")]
pub struct PyRunningMeanStd {
    inner: RunningMeanStd,
}

#[pymethods]
impl PyRunningMeanStd {
    #[new]
    fn new(dim: &Bound<'_, PyAny>) -> PyResult<Self> {
        guard(|| {
            Ok(PyRunningMeanStd {
                inner: RunningMeanStd::new(dim_arg(dim, "dim")?)?,
            })
        })
    }

    #[getter]
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    #[getter]
    fn count(&self) -> f64 {
        self.inner.count()
    }
    #[getter]
    fn mean<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.mean())
    }
    #[getter]
    fn var<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.var())
    }

    /// Adds a batch of rows (float64, shape (n, dim)).
    fn update(&mut self, batch: PyReadonlyArray2<'_, f64>) -> PyResult<()> {
        guard(|| {
            expect_shape(
                "batch",
                batch.shape(),
                &[batch.shape()[0], self.inner.dim()],
            )?;
            let rows = batch.shape()[0];
            Ok(self.inner.update(contiguous(&batch, "batch")?, rows)?)
        })
    }

    /// Merges `other`'s statistics into these.
    fn merge(&mut self, other: PyRef<'_, PyRunningMeanStd>) -> PyResult<()> {
        guard(|| Ok(self.inner.merge(&other.inner)?))
    }

    /// `(x − mean) / sqrt(var + eps)` for float32 rows, clipped when `clip` is given.
    #[pyo3(signature = (x, eps=1e-8, clip=None))]
    fn normalize<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray2<'py, f32>,
        eps: f64,
        clip: Option<f32>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        guard(|| {
            expect_shape("x", x.shape(), &[x.shape()[0], self.inner.dim()])?;
            let (rows, dim) = (x.shape()[0], self.inner.dim());
            let values = try_vec(
                &format!("x of shape ({rows}, {dim}) (the normalized rows)"),
                rows * dim,
                0.0f32,
            )?;
            let mut out = Array2::from_shape_vec((rows, dim), values)
                .map_err(|e| PyValueError::new_err(e.to_string()))?;
            self.inner.normalize(
                contiguous(&x, "x")?,
                out.as_slice_mut()
                    .ok_or_else(|| PyValueError::new_err("alloc"))?,
                eps,
                clip,
            )?;
            Ok(PyArray2::from_owned_array(py, out))
        })
    }

    /// Replaces the statistics.
    fn set_state(&mut self, mean: Vec<f64>, var: Vec<f64>, count: f64) -> PyResult<()> {
        guard(|| {
            if mean.len() != self.inner.dim() {
                return Err(PyValueError::new_err(format!(
                    "mean must have {} values, got {}",
                    self.inner.dim(),
                    mean.len()
                )));
            }
            self.inner = RunningMeanStd::from_parts(mean, var, count)?;
            Ok(())
        })
    }
}

// ---------------------------------------------------------------------------------------
// Feature extraction

/// The shared input layout of a set of tasks: per task (obs_dim, act_dim, discrete).
#[pyclass(name = "FeatureLayout", module = "dtail._rust", frozen)]
pub struct PyFeatureLayout {
    inner: Layout,
}

#[pymethods]
impl PyFeatureLayout {
    #[new]
    #[pyo3(signature = (tasks, include_action=true))]
    fn new(
        tasks: Vec<(Bound<'_, PyAny>, Bound<'_, PyAny>, bool)>,
        include_action: bool,
    ) -> PyResult<Self> {
        guard(|| {
            let mut shapes = Vec::with_capacity(tasks.len());
            for (k, (obs_dim, act_dim, discrete)) in tasks.iter().enumerate() {
                shapes.push(TaskShape {
                    obs_dim: dim_arg(obs_dim, &format!("tasks[{k}].obs_dim"))?,
                    act_dim: dim_arg(act_dim, &format!("tasks[{k}].act_dim"))?,
                    discrete: *discrete,
                });
            }
            Ok(PyFeatureLayout {
                inner: Layout::new(shapes, include_action)?,
            })
        })
    }
    #[getter]
    fn width(&self) -> usize {
        self.inner.width()
    }
    #[getter]
    fn max_obs_dim(&self) -> usize {
        self.inner.max_obs()
    }
    #[getter]
    fn max_act_dim(&self) -> usize {
        self.inner.max_act()
    }
    #[getter]
    fn include_action(&self) -> bool {
        self.inner.include_action()
    }
    #[getter]
    fn tasks(&self) -> Vec<(usize, usize, bool)> {
        self.inner
            .tasks()
            .iter()
            .map(|t| (t.obs_dim, t.act_dim, t.discrete))
            .collect()
    }
}

/// Builds network inputs into `out` (float32, (n, layout.width)).
#[pyfunction]
#[pyo3(signature = (layout, obs, act, task, task_ids, obs_rms, eps, clip, out))]
#[allow(clippy::too_many_arguments)]
fn build_inputs(
    py: Python<'_>,
    layout: PyRef<'_, PyFeatureLayout>,
    obs: PyReadonlyArray2<'_, f32>,
    act: Option<PyReadonlyArray2<'_, f32>>,
    task: &Bound<'_, PyAny>,
    task_ids: Option<PyReadonlyArray1<'_, i64>>,
    obs_rms: Option<PyRef<'_, PyRunningMeanStd>>,
    eps: f64,
    clip: Option<f32>,
    out: Bound<'_, PyArray2<f32>>,
) -> PyResult<()> {
    guard(|| {
        let rows = obs.shape()[0];
        expect_shape("out", out.shape(), &[rows, layout.inner.width()])?;
        let obs_s = contiguous(&obs, "obs")?;
        let act_s = match &act {
            Some(a) => Some((contiguous(a, "act")?, a.shape()[1])),
            None => None,
        };
        let ids = match &task_ids {
            Some(ids) => TaskIds::PerRow(contiguous(ids, "task")?),
            None => TaskIds::One(i64_arg(task, "task")?),
        };
        let stats = obs_rms.map(|r| {
            let mean: Vec<f32> = r.inner.mean().iter().map(|m| *m as f32).collect();
            (mean, r.inner.inv_std(eps))
        });
        let norm = stats.as_ref().map(|(m, s)| Normalizer {
            mean: m,
            inv_std: s,
            clip: clip.unwrap_or(f32::INFINITY),
        });
        let mut out_rw = out
            .try_readwrite()
            .map_err(|_| PyValueError::new_err("out is already borrowed"))?;
        let out_s = out_rw
            .as_slice_mut()
            .map_err(|_| PyValueError::new_err("out must be a C-contiguous array"))?;
        let l = &layout.inner;
        let cols = obs.shape()[1];
        let run = |o: &mut [f32]| {
            features::build_inputs(l, obs_s, cols, act_s, ids, norm.as_ref(), rows, o)
        };
        if rows * l.width() > RELEASE_GIL_ABOVE {
            py.detach(|| run(out_s))?;
        } else {
            run(out_s)?;
        }
        Ok(())
    })
}

/// A compiled inference plan of an MLP over borrowed float32 parameter arrays.
#[pyclass(name = "MlpPlan", module = "dtail._rust", frozen)]
pub struct PyMlpPlan {
    weights: Vec<Py<PyArray2<f32>>>,
    biases: Vec<Option<Py<PyArray1<f32>>>>,
    activations: Vec<Activation>,
    dims: Vec<(usize, usize)>,
}

#[pymethods]
impl PyMlpPlan {
    #[new]
    fn new(
        py: Python<'_>,
        weights: Vec<Py<PyArray2<f32>>>,
        biases: Vec<Option<Py<PyArray1<f32>>>>,
        activations: Vec<String>,
    ) -> PyResult<Self> {
        guard(|| {
            if weights.len() != biases.len() || weights.len() != activations.len() {
                return Err(PyValueError::new_err(format!(
                    "weights, biases and activations must have the same length, got {}, {} and {}",
                    weights.len(),
                    biases.len(),
                    activations.len()
                )));
            }
            let acts = activations
                .iter()
                .map(|a| Activation::parse(a))
                .collect::<Result<Vec<_>, _>>()?;
            let mut dims = Vec::with_capacity(weights.len());
            for (k, w) in weights.iter().enumerate() {
                let w = w.bind(py);
                if !w.is_c_contiguous() {
                    return Err(PyValueError::new_err(format!(
                        "weights[{k}] must be C-contiguous"
                    )));
                }
                let (n_out, n_in) = (w.shape()[0], w.shape()[1]);
                if let Some(b) = &biases[k] {
                    let b = b.bind(py);
                    if !b.is_c_contiguous() || b.shape() != [n_out] {
                        return Err(PyValueError::new_err(format!(
                            "biases[{k}] must be a C-contiguous array of shape ({n_out},)"
                        )));
                    }
                }
                dims.push((n_in, n_out));
            }
            let plan = PyMlpPlan {
                weights,
                biases,
                activations: acts,
                dims,
            };
            plan.with_layers(py, mlp::check_layers)?;
            Ok(plan)
        })
    }

    /// Number of inputs of the first layer.
    #[getter]
    fn n_in(&self) -> usize {
        self.dims.first().map(|d| d.0).unwrap_or(0)
    }
    /// Number of outputs of the last layer.
    #[getter]
    fn n_out(&self) -> usize {
        self.dims.last().map(|d| d.1).unwrap_or(0)
    }
    /// Multiply-adds per input row.
    #[getter]
    fn flops_per_row(&self) -> usize {
        self.dims.iter().map(|(i, o)| i * o).sum()
    }

    /// The forward pass of float32 rows `x` (n, n_in).
    fn forward<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        guard(|| {
            let rows = x.shape()[0];
            expect_shape("x", x.shape(), &[rows, self.n_in()])?;
            let xs = contiguous(&x, "x")?;
            let n_out = self.n_out();
            // the output plus two intermediate activations of the widest layer
            let widest = self
                .dims
                .iter()
                .map(|(i, o)| (*i).max(*o))
                .max()
                .unwrap_or(0);
            check_bytes(
                &format!("x with {rows} rows (the activations of the forward pass)"),
                rows as u128,
                4 * (n_out as u128 + 2 * widest as u128),
            )?;
            let values = try_vec(&format!("x with {rows} rows"), rows * n_out, 0.0f32)?;
            let mut out = Array2::from_shape_vec((rows, n_out), values)
                .map_err(|e| PyValueError::new_err(e.to_string()))?;
            let o = out
                .as_slice_mut()
                .ok_or_else(|| PyValueError::new_err("alloc"))?;
            let big = rows * self.flops_per_row() > 64 * RELEASE_GIL_ABOVE;
            self.with_layers(py, |layers| {
                if big {
                    py.detach(|| mlp::forward(layers, xs, rows, o))
                } else {
                    mlp::forward(layers, xs, rows, o)
                }
            })?;
            Ok(PyArray2::from_owned_array(py, out))
        })
    }
}

/// Panics inside [`guard`] with `message`: the self-test of the last line of defence (the
/// tests check that it reaches Python as a `RuntimeError`, not as `PanicException`).
#[pyfunction]
fn _panic_for_tests(message: &str) -> PyResult<()> {
    guard(|| panic!("{message}"))
}

/// The MLP kernel this CPU runs: "avx2+fma" or "generic".
#[pyfunction]
fn mlp_kernel() -> &'static str {
    mlp::kernel()
}

impl PyMlpPlan {
    fn with_layers<R>(
        &self,
        py: Python<'_>,
        f: impl FnOnce(&[Dense<'_>]) -> Result<R, CoreError>,
    ) -> PyResult<R> {
        let ws: Vec<Bound<'_, PyArray2<f32>>> =
            self.weights.iter().map(|w| w.bind(py).clone()).collect();
        let bs: Vec<Option<Bound<'_, PyArray1<f32>>>> = self
            .biases
            .iter()
            .map(|b| b.as_ref().map(|b| b.bind(py).clone()))
            .collect();
        let mut layers = Vec::with_capacity(ws.len());
        for (k, w) in ws.iter().enumerate() {
            // SAFETY: the plan holds references to the arrays (so they stay alive), their
            // contiguity was checked at construction and numpy arrays cannot be resized while
            // referenced. Only reads are made; the parameters are owned by the caller's model.
            let weight = unsafe { w.as_slice() }.map_err(|_| {
                PyValueError::new_err(format!("weights[{k}] is no longer contiguous"))
            })?;
            let bias = match &bs[k] {
                Some(b) => Some(unsafe { b.as_slice() }.map_err(|_| {
                    PyValueError::new_err(format!("biases[{k}] is no longer contiguous"))
                })?),
                None => None,
            };
            let (n_in, n_out) = self.dims[k];
            layers.push(Dense {
                weight,
                bias,
                n_in,
                n_out,
                activation: self.activations[k],
            });
        }
        Ok(f(&layers)?)
    }
}

// ---------------------------------------------------------------------------------------
// Repetition schedules

/// Review the source task with probability `lam` at every step.
#[pyclass(name = "BernoulliSchedule", module = "dtail._rust")]
pub struct PyBernoulli {
    inner: Bernoulli,
}

#[pymethods]
impl PyBernoulli {
    #[new]
    #[pyo3(signature = (lam, seed))]
    fn new(lam: f64, seed: &Bound<'_, PyAny>) -> PyResult<Self> {
        guard(|| {
            Ok(PyBernoulli {
                inner: Bernoulli::new(lam, u64_arg(seed, "seed")?)?,
            })
        })
    }
    fn step(&mut self) -> PyResult<bool> {
        guard(|| Ok(self.inner.step()))
    }
    #[getter]
    fn lam(&self) -> f64 {
        self.inner.lam()
    }
    #[getter]
    fn steps(&self) -> u64 {
        self.inner.steps()
    }
    #[getter]
    fn reviews(&self) -> u64 {
        self.inner.reviews()
    }
    #[getter]
    fn rng_state(&self) -> [u64; 4] {
        self.inner.rng_state()
    }
    /// Restores (lam, rng_state, steps, reviews).
    fn restore(
        &mut self,
        lam: f64,
        rng_state: &Bound<'_, PyAny>,
        steps: &Bound<'_, PyAny>,
        reviews: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        guard(|| {
            self.inner = Bernoulli::from_parts(
                lam,
                rng_state_arg(rng_state, "rng_state")?,
                u64_arg(steps, "steps")?,
                u64_arg(reviews, "reviews")?,
            )?;
            Ok(())
        })
    }
}

/// Spaced repetition on the forgetting curve R = exp(−t / S).
#[pyclass(name = "ForgettingCurveSchedule", module = "dtail._rust")]
pub struct PyForgettingCurve {
    inner: ForgettingCurve,
}

#[pymethods]
impl PyForgettingCurve {
    #[new]
    #[pyo3(signature = (initial_strength, growth, threshold))]
    fn new(initial_strength: f64, growth: f64, threshold: f64) -> PyResult<Self> {
        guard(|| {
            Ok(PyForgettingCurve {
                inner: ForgettingCurve::new(initial_strength, growth, threshold)?,
            })
        })
    }
    fn step(&mut self) -> PyResult<bool> {
        guard(|| Ok(self.inner.step()))
    }
    #[getter]
    fn retention(&self) -> f64 {
        self.inner.retention()
    }
    #[getter]
    fn initial_strength(&self) -> f64 {
        self.inner.initial_strength()
    }
    #[getter]
    fn growth(&self) -> f64 {
        self.inner.growth()
    }
    #[getter]
    fn threshold(&self) -> f64 {
        self.inner.threshold()
    }
    #[getter]
    fn strength(&self) -> f64 {
        self.inner.strength()
    }
    #[getter]
    fn since_review(&self) -> u64 {
        self.inner.since_review()
    }
    #[getter]
    fn steps(&self) -> u64 {
        self.inner.steps()
    }
    #[getter]
    fn reviews(&self) -> u64 {
        self.inner.reviews()
    }
    /// Restores (initial_strength, growth, threshold, strength, since_review, steps, reviews).
    #[allow(clippy::too_many_arguments)]
    fn restore(
        &mut self,
        initial_strength: f64,
        growth: f64,
        threshold: f64,
        strength: f64,
        since_review: &Bound<'_, PyAny>,
        steps: &Bound<'_, PyAny>,
        reviews: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        guard(|| {
            self.inner = ForgettingCurve::from_parts(
                initial_strength,
                growth,
                threshold,
                strength,
                u64_arg(since_review, "since_review")?,
                u64_arg(steps, "steps")?,
                u64_arg(reviews, "reviews")?,
            )?;
            Ok(())
        })
    }
}

/// dtail's native core.
#[pymodule]
fn _rust(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyReplayBuffer>()?;
    m.add_class::<PyRunningMeanStd>()?;
    m.add_class::<PyFeatureLayout>()?;
    m.add_class::<PyMlpPlan>()?;
    m.add_class::<PyBernoulli>()?;
    m.add_class::<PyForgettingCurve>()?;
    m.add_function(wrap_pyfunction!(gae, m)?)?;
    m.add_function(wrap_pyfunction!(mlp_kernel, m)?)?;
    m.add_function(wrap_pyfunction!(_panic_for_tests, m)?)?;
    m.add_function(wrap_pyfunction!(rewards_from_logits, m)?)?;
    m.add_function(wrap_pyfunction!(contrastive_cosine, m)?)?;
    m.add_function(wrap_pyfunction!(feature_distance, m)?)?;
    m.add_function(wrap_pyfunction!(bce_with_logits, m)?)?;
    m.add_function(wrap_pyfunction!(build_inputs, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("MAX_ALLOC_BYTES", limits::MAX_ALLOC_BYTES)?;
    m.add("MAX_DIM", limits::MAX_DIM)?;
    Ok(())
}
