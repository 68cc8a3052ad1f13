//! Fixed-capacity ring buffer of transitions with per-row metadata.
//!
//! Fields are stored row-major in one `Vec` each and never reallocated, so the Python
//! layer can hand out zero-copy views of them. Filtered sampling (by task, by step index)
//! goes through an index that is rebuilt lazily after rows were added.

use std::collections::{BTreeMap, HashMap};
use std::io::Write;

use crate::error::{check_len, CoreError, CoreResult};
use crate::limits::{self, check_bytes, check_dim, try_vec, try_with_capacity, MAX_ALLOC_BYTES};
use crate::rng::Rng;

/// Rows to append, `n` transitions, every field row-major.
pub struct Rows<'a> {
    pub obs: &'a [f32],
    pub act: &'a [f32],
    pub rew: &'a [f32],
    pub next_obs: &'a [f32],
    pub done: &'a [f32],
    pub episode: &'a [i64],
    pub t: &'a [i64],
    pub task: &'a [i64],
}

/// Destination of a sample of `n` rows, every field row-major.
pub struct RowsMut<'a> {
    pub obs: &'a mut [f32],
    pub act: &'a mut [f32],
    pub rew: &'a mut [f32],
    pub next_obs: &'a mut [f32],
    pub done: &'a mut [f32],
    pub episode: &'a mut [i64],
    pub t: &'a mut [i64],
    pub task: &'a mut [i64],
}

/// Which rows a sample draws from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Selector {
    /// Every stored row.
    All,
    /// Rows of one task.
    Task(i64),
    /// Rows whose step index is `t` (the nearest stored `t` when none is), optionally
    /// restricted to one task.
    Aligned { t: i64, task: Option<i64> },
}

#[derive(Debug, Default)]
struct Index {
    by_task: HashMap<i64, Vec<u32>>,
    by_t: BTreeMap<i64, Vec<u32>>,
    by_task_t: BTreeMap<(i64, i64), Vec<u32>>,
}

/// The float fields a buffer stores, in file order.
pub const FLOAT_FIELDS: [&str; 5] = ["obs", "act", "rew", "next_obs", "done"];
/// The int64 metadata fields, in file order.
pub const INT_FIELDS: [&str; 3] = ["episode", "t", "task"];

const MAGIC: &[u8; 8] = b"DTAILRB\0";
const FORMAT_VERSION: u32 = 1;
const HEADER_LEN: usize = 8 + 4 + 5 * 8 + 4 * 8;

/// Where a field lives inside a record, in units of its element type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FieldLayout {
    /// Offset of the field inside a record (f32 units for float fields, i64 units for ints).
    pub offset: usize,
    /// Values per row.
    pub width: usize,
    /// Distance between consecutive rows (same units as `offset`).
    pub row_stride: usize,
    /// Whether the field is int64 (else float32).
    pub is_int: bool,
}

/// A ring buffer of transitions.
///
/// Rows are stored as records (array of structs): `obs | next_obs | act | rew | done` as
/// float32, padded to 8 bytes, then `episode | t | task` as int64. A sampled row is then one
/// contiguous run of memory, which halves the cache misses of random sampling compared with
/// one array per field; per-field views are strided.
#[derive(Debug)]
pub struct ReplayStorage {
    capacity: usize,
    obs_dim: usize,
    act_dim: usize,
    /// u64 words per record.
    rec_words: usize,
    /// u64 words of the float part of a record.
    float_words: usize,
    data: Vec<u64>,
    len: usize,
    pos: usize,
    rng: Rng,
    index: Option<Index>,
}

impl ReplayStorage {
    /// An empty buffer of `capacity` rows.
    pub fn new(capacity: usize, obs_dim: usize, act_dim: usize, seed: u64) -> CoreResult<Self> {
        if capacity == 0 {
            return Err(CoreError::value("capacity must be positive, got 0"));
        }
        if capacity > u32::MAX as usize {
            return Err(CoreError::value(format!(
                "capacity must be at most {}, got {capacity}",
                u32::MAX
            )));
        }
        if obs_dim == 0 {
            return Err(CoreError::value("obs_dim must be positive, got 0"));
        }
        if act_dim == 0 {
            return Err(CoreError::value("act_dim must be positive, got 0"));
        }
        check_dim("obs_dim", obs_dim)?;
        check_dim("act_dim", act_dim)?;
        // cannot overflow: both dims are at most MAX_DIM = 2^24
        let n_floats = 2 * obs_dim + act_dim + 2;
        let float_words = n_floats.div_ceil(2);
        let rec_words = float_words + 3;
        let what = format!(
            "capacity {capacity} (a replay buffer of {capacity} rows of {} bytes)",
            rec_words * 8
        );
        let total = check_bytes(&what, capacity as u128, (rec_words * 8) as u128)? / 8;
        Ok(ReplayStorage {
            capacity,
            obs_dim,
            act_dim,
            rec_words,
            float_words,
            data: try_vec(&what, total, 0u64)?,
            len: 0,
            pos: 0,
            rng: Rng::seed_from_u64(seed),
            index: None,
        })
    }

    pub fn capacity(&self) -> usize {
        self.capacity
    }
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    pub fn act_dim(&self) -> usize {
        self.act_dim
    }
    /// Number of stored rows.
    pub fn len(&self) -> usize {
        self.len
    }
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Storage row the next added transition goes to.
    pub fn pos(&self) -> usize {
        self.pos
    }
    pub fn rng_state(&self) -> [u64; 4] {
        self.rng.state()
    }
    pub fn set_rng_state(&mut self, state: [u64; 4]) -> CoreResult<()> {
        self.rng = Rng::from_state(state)?;
        Ok(())
    }

    /// Where `field` lives inside a record.
    pub fn field_layout(&self, field: &str) -> CoreResult<FieldLayout> {
        let (od, ad) = (self.obs_dim, self.act_dim);
        let fs = 2 * self.rec_words;
        let f = |offset, width| FieldLayout {
            offset,
            width,
            row_stride: fs,
            is_int: false,
        };
        let i = |k| FieldLayout {
            offset: self.float_words + k,
            width: 1,
            row_stride: self.rec_words,
            is_int: true,
        };
        match field {
            "obs" => Ok(f(0, od)),
            "next_obs" => Ok(f(od, od)),
            "act" => Ok(f(2 * od, ad)),
            "rew" => Ok(f(2 * od + ad, 1)),
            "done" => Ok(f(2 * od + ad + 1, 1)),
            "episode" => Ok(i(0)),
            "t" => Ok(i(1)),
            "task" => Ok(i(2)),
            _ => Err(CoreError::value(format!(
                "unknown field {field:?}; fields are obs, act, rew, next_obs, done, episode, t, task"
            ))),
        }
    }

    /// The whole storage seen as float32 values (use with [`ReplayStorage::field_layout`]).
    pub fn floats(&self) -> &[f32] {
        bytemuck::cast_slice(&self.data)
    }

    /// The whole storage seen as int64 values (use with [`ReplayStorage::field_layout`]).
    pub fn ints(&self) -> &[i64] {
        bytemuck::cast_slice(&self.data)
    }

    /// Bytes one sampled row costs: its output values plus its 8-byte index.
    pub fn sample_bytes_per_row(&self) -> usize {
        (2 * self.obs_dim + self.act_dim + 2) * 4 + 3 * 8 + 8
    }

    /// Checks that a sample of `n` rows fits [`limits::MAX_ALLOC_BYTES`].
    pub fn check_batch_size(&self, n: u128) -> CoreResult<()> {
        check_bytes(
            &format!("batch_size {n}"),
            n,
            self.sample_bytes_per_row() as u128,
        )
        .map(|_| ())
    }

    /// The stored values of `field` of storage row `row`, as f32 (ints converted).
    pub fn row_values(&self, field: &str, row: usize) -> CoreResult<Vec<f64>> {
        if row >= self.len {
            return Err(CoreError::value(format!(
                "row {row} out of range for {} stored rows",
                self.len
            )));
        }
        let l = self.field_layout(field)?;
        let start = row * l.row_stride + l.offset;
        Ok(if l.is_int {
            self.ints()[start..start + l.width]
                .iter()
                .map(|v| *v as f64)
                .collect()
        } else {
            self.floats()[start..start + l.width]
                .iter()
                .map(|v| *v as f64)
                .collect()
        })
    }

    /// Appends `n` rows (n = `rows.rew.len()`), overwriting the oldest when full.
    pub fn add(&mut self, rows: &Rows<'_>) -> CoreResult<()> {
        let n = rows.rew.len();
        check_len("obs", rows.obs.len(), n, self.obs_dim)?;
        check_len("act", rows.act.len(), n, self.act_dim)?;
        check_len("next_obs", rows.next_obs.len(), n, self.obs_dim)?;
        check_len("done", rows.done.len(), n, 1)?;
        check_len("episode", rows.episode.len(), n, 1)?;
        check_len("t", rows.t.len(), n, 1)?;
        check_len("task", rows.task.len(), n, 1)?;
        if n == 0 {
            return Ok(());
        }
        // Only the last `capacity` rows of an oversized batch survive.
        let skip = n.saturating_sub(self.capacity);
        if skip > 0 {
            self.pos = (self.pos + skip) % self.capacity;
        }
        let (od, ad, rw, fw) = (self.obs_dim, self.act_dim, self.rec_words, self.float_words);
        for q in skip..n {
            let p = self.pos;
            let rec = &mut self.data[p * rw..(p + 1) * rw];
            let (fpart, ipart) = rec.split_at_mut(fw);
            let fl: &mut [f32] = bytemuck::cast_slice_mut(fpart);
            fl[..od].copy_from_slice(&rows.obs[q * od..(q + 1) * od]);
            fl[od..2 * od].copy_from_slice(&rows.next_obs[q * od..(q + 1) * od]);
            fl[2 * od..2 * od + ad].copy_from_slice(&rows.act[q * ad..(q + 1) * ad]);
            fl[2 * od + ad] = rows.rew[q];
            fl[2 * od + ad + 1] = rows.done[q];
            ipart[0] = rows.episode[q] as u64;
            ipart[1] = rows.t[q] as u64;
            ipart[2] = rows.task[q] as u64;
            self.pos = (p + 1) % self.capacity;
        }
        self.len = (self.len + (n - skip)).min(self.capacity);
        self.index = None;
        Ok(())
    }

    fn ensure_index(&mut self) {
        if self.index.is_none() {
            let mut idx = Index::default();
            let ints = self.ints();
            let (rw, fw) = (self.rec_words, self.float_words);
            for row in 0..self.len {
                let (t, task) = (ints[row * rw + fw + 1], ints[row * rw + fw + 2]);
                idx.by_task.entry(task).or_default().push(row as u32);
                idx.by_t.entry(t).or_default().push(row as u32);
                idx.by_task_t.entry((task, t)).or_default().push(row as u32);
            }
            self.index = Some(idx);
        }
    }

    /// The task ids present in the buffer, sorted.
    pub fn tasks(&mut self) -> Vec<i64> {
        self.ensure_index();
        let mut tasks: Vec<i64> = self
            .index
            .as_ref()
            .map(|i| i.by_task.keys().copied().collect())
            .unwrap_or_default();
        tasks.sort_unstable();
        tasks
    }

    /// Draws `n` row indices (with replacement) from the rows `selector` picks.
    pub fn sample_indices(&mut self, n: usize, selector: Selector) -> CoreResult<Vec<usize>> {
        if n == 0 {
            return Err(CoreError::value("batch_size must be positive, got 0"));
        }
        self.check_batch_size(n as u128)?;
        if self.len == 0 {
            return Err(CoreError::value("cannot sample from an empty buffer"));
        }
        let mut out = try_with_capacity(&format!("batch_size {n}"), n)?;
        if selector == Selector::All {
            let len = self.len as u64;
            for _ in 0..n {
                out.push(self.rng.below(len) as usize);
            }
            return Ok(out);
        }
        self.ensure_index();
        let rows = match (self.index.as_ref(), selector) {
            (Some(idx), Selector::Task(task)) => idx.by_task.get(&task),
            (Some(idx), Selector::Aligned { t, task: None }) => {
                let lo = idx.by_t.range(..=t).next_back().map(|(k, v)| (*k, v));
                let hi = idx.by_t.range(t..).next().map(|(k, v)| (*k, v));
                choose_nearest(lo, hi, t)
            }
            (
                Some(idx),
                Selector::Aligned {
                    t,
                    task: Some(task),
                },
            ) => {
                let lo = idx
                    .by_task_t
                    .range((task, i64::MIN)..=(task, t))
                    .next_back();
                let hi = idx.by_task_t.range((task, t)..=(task, i64::MAX)).next();
                choose_nearest(lo.map(|(k, v)| (k.1, v)), hi.map(|(k, v)| (k.1, v)), t)
            }
            _ => None,
        };
        match rows {
            Some(rows) => {
                let len = rows.len() as u64;
                for _ in 0..n {
                    out.push(rows[self.rng.below(len) as usize] as usize);
                }
                Ok(out)
            }
            None => {
                let task = match selector {
                    Selector::Task(k) | Selector::Aligned { task: Some(k), .. } => k,
                    _ => 0,
                };
                let tasks = self.tasks();
                Err(CoreError::value(format!(
                    "unknown task id {task}: the buffer holds rows of tasks {tasks:?}"
                )))
            }
        }
    }

    /// Copies the rows `indices` into `out` (every field of `out` sized for them).
    pub fn gather(&self, indices: &[usize], out: &mut RowsMut<'_>) -> CoreResult<()> {
        let n = indices.len();
        let (od, ad) = (self.obs_dim, self.act_dim);
        check_len("out.obs", out.obs.len(), n, od)?;
        check_len("out.act", out.act.len(), n, ad)?;
        check_len("out.next_obs", out.next_obs.len(), n, od)?;
        check_len("out.rew", out.rew.len(), n, 1)?;
        check_len("out.done", out.done.len(), n, 1)?;
        check_len("out.episode", out.episode.len(), n, 1)?;
        check_len("out.t", out.t.len(), n, 1)?;
        check_len("out.task", out.task.len(), n, 1)?;
        if let Some(&bad) = indices.iter().find(|&&r| r >= self.len) {
            return Err(CoreError::value(format!(
                "row index {bad} out of range for {} stored rows",
                self.len
            )));
        }
        let (rw, fw) = (self.rec_words, self.float_words);
        let data = &self.data;
        const AHEAD: usize = 6;
        for (k, &r) in indices.iter().enumerate() {
            if let Some(&ahead) = indices.get(k + AHEAD) {
                prefetch_record(&data[ahead * rw..(ahead + 1) * rw]);
            }
            let rec = &data[r * rw..(r + 1) * rw];
            let fl: &[f32] = bytemuck::cast_slice(&rec[..fw]);
            out.obs[k * od..(k + 1) * od].copy_from_slice(&fl[..od]);
            out.next_obs[k * od..(k + 1) * od].copy_from_slice(&fl[od..2 * od]);
            out.act[k * ad..(k + 1) * ad].copy_from_slice(&fl[2 * od..2 * od + ad]);
            out.rew[k] = fl[2 * od + ad];
            out.done[k] = fl[2 * od + ad + 1];
            out.episode[k] = rec[fw] as i64;
            out.t[k] = rec[fw + 1] as i64;
            out.task[k] = rec[fw + 2] as i64;
        }
        Ok(())
    }

    /// Samples `out`-many rows into `out`.
    pub fn sample_into(&mut self, selector: Selector, out: &mut RowsMut<'_>) -> CoreResult<()> {
        let idx = self.sample_indices(out.rew.len(), selector)?;
        self.gather(&idx, out)
    }

    /// Serializes the buffer (stored rows, write position and RNG state) with a CRC32
    /// checksum.
    pub fn to_bytes(&self) -> CoreResult<Vec<u8>> {
        let n = self.len;
        // cannot overflow: the storage itself (larger than this) fit MAX_ALLOC_BYTES
        let size = HEADER_LEN + n * (3 * 8 + (2 * self.obs_dim + self.act_dim + 2) * 4) + 4;
        let mut buf = try_with_capacity(&format!("the file of a buffer of {n} rows"), size)?;
        buf.extend_from_slice(MAGIC);
        buf.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        for v in [
            self.capacity,
            self.obs_dim,
            self.act_dim,
            self.len,
            self.pos,
        ] {
            buf.extend_from_slice(&(v as u64).to_le_bytes());
        }
        for s in self.rng.state() {
            buf.extend_from_slice(&s.to_le_bytes());
        }
        for field in FLOAT_FIELDS {
            let l = self.field_layout(field).unwrap_or(FieldLayout {
                offset: 0,
                width: 0,
                row_stride: 0,
                is_int: false,
            });
            let fl = self.floats();
            for row in 0..n {
                let start = row * l.row_stride + l.offset;
                for v in &fl[start..start + l.width] {
                    buf.extend_from_slice(&v.to_le_bytes());
                }
            }
        }
        for field in INT_FIELDS {
            let l = self.field_layout(field).unwrap_or(FieldLayout {
                offset: 0,
                width: 0,
                row_stride: 0,
                is_int: true,
            });
            let ints = self.ints();
            for row in 0..n {
                buf.extend_from_slice(&ints[row * l.row_stride + l.offset].to_le_bytes());
            }
        }
        let crc = crc32fast::hash(&buf);
        buf.extend_from_slice(&crc.to_le_bytes());
        Ok(buf)
    }

    /// Parses [`ReplayStorage::to_bytes`]' output; `source` names it in errors.
    pub fn from_bytes(bytes: &[u8], source: &str) -> CoreResult<Self> {
        if bytes.len() < 8 || &bytes[..8] != MAGIC {
            return Err(CoreError::value(format!(
                "{source} is not a dtail replay buffer file (bad magic bytes)"
            )));
        }
        if bytes.len() < HEADER_LEN + 4 {
            return Err(CoreError::value(format!(
                "{source} is truncated: {} bytes, shorter than the header",
                bytes.len()
            )));
        }
        let mut r = Reader { bytes, pos: 8 };
        let version = r.u32();
        if version != FORMAT_VERSION {
            return Err(CoreError::value(format!(
                "{source} has replay buffer format version {version}; this dtail reads version {FORMAT_VERSION}"
            )));
        }
        let dims: Vec<u64> = (0..5).map(|_| r.u64()).collect();
        let state = [r.u64(), r.u64(), r.u64(), r.u64()];
        let to_usize = |v: u64, what: &str| -> CoreResult<usize> {
            usize::try_from(v)
                .map_err(|_| CoreError::value(format!("{source}: {what} {v} is too large")))
        };
        let capacity = to_usize(dims[0], "capacity")?;
        let obs_dim = to_usize(dims[1], "obs_dim")?;
        let act_dim = to_usize(dims[2], "act_dim")?;
        let len = to_usize(dims[3], "len")?;
        let pos = to_usize(dims[4], "pos")?;
        let row_bytes = obs_dim
            .checked_mul(2)
            .and_then(|b| b.checked_add(act_dim))
            .and_then(|b| b.checked_add(2))
            .and_then(|b| b.checked_mul(4))
            .and_then(|b| b.checked_add(3 * 8))
            .ok_or_else(|| {
                CoreError::value(format!(
                    "{source}: corrupt header (obs_dim {obs_dim}, act_dim {act_dim})"
                ))
            })?;
        let expected = len
            .checked_mul(row_bytes)
            .and_then(|b| b.checked_add(HEADER_LEN + 4))
            .ok_or_else(|| CoreError::value(format!("{source}: corrupt header (len {len})")))?;
        if bytes.len() != expected {
            return Err(CoreError::value(format!(
                "{source} is truncated or corrupt: expected {expected} bytes, found {}",
                bytes.len()
            )));
        }
        let body = &bytes[..bytes.len() - 4];
        let stored = u32::from_le_bytes(bytes[bytes.len() - 4..].try_into().unwrap_or([0; 4]));
        if crc32fast::hash(body) != stored {
            return Err(CoreError::value(format!(
                "{source} is corrupt: checksum mismatch"
            )));
        }
        if len > capacity || (pos >= capacity) || (len < capacity && pos != len) {
            return Err(CoreError::value(format!(
                "{source}: inconsistent header (capacity {capacity}, len {len}, pos {pos})"
            )));
        }
        // the header's sizes are checked against the limits before anything is allocated
        let mut s = ReplayStorage::new(capacity, obs_dim, act_dim, 0).map_err(|e| match e {
            CoreError::Value(m) => CoreError::Value(format!("{source}: {m}")),
            CoreError::Memory(m) => CoreError::Memory(format!("{source}: {m}")),
            other => other,
        })?;
        s.rng = Rng::from_state(state)
            .map_err(|e| CoreError::value(format!("{source}: corrupt generator state: {e}")))?;
        s.len = len;
        s.pos = pos;
        for field in FLOAT_FIELDS {
            let l = s.field_layout(field)?;
            let fl: &mut [f32] = bytemuck::cast_slice_mut(&mut s.data);
            for row in 0..len {
                let start = row * l.row_stride + l.offset;
                for v in fl[start..start + l.width].iter_mut() {
                    *v = r.f32();
                }
            }
        }
        for field in INT_FIELDS {
            let l = s.field_layout(field)?;
            let ints: &mut [i64] = bytemuck::cast_slice_mut(&mut s.data);
            for row in 0..len {
                ints[row * l.row_stride + l.offset] = r.i64();
            }
        }
        Ok(s)
    }

    /// Writes the buffer to `path` atomically (temporary file, fsync, rename).
    pub fn save(&self, path: &str) -> CoreResult<()> {
        let bytes = self.to_bytes()?;
        write_atomically(path, &bytes)
    }

    /// Reads a buffer written by [`ReplayStorage::save`]; a file larger than
    /// [`limits::MAX_ALLOC_BYTES`] is refused before it is read.
    pub fn load(path: &str) -> CoreResult<Self> {
        use std::io::Read;
        let mut f = std::fs::File::open(path).map_err(|e| CoreError::io(path, &e))?;
        let size = f.metadata().map_err(|e| CoreError::io(path, &e))?.len();
        if size > MAX_ALLOC_BYTES as u64 {
            return Err(CoreError::value(format!(
                "{path} is {size} bytes ({}), above {}; it is no replay buffer this dtail can load",
                limits::human_bytes(size as u128),
                limits::limit_text()
            )));
        }
        let mut bytes = try_with_capacity(&format!("reading {path}"), size as usize)?;
        // read at most one byte more than the limit, in case the file grew meanwhile
        (&mut f)
            .take(MAX_ALLOC_BYTES as u64 + 1)
            .read_to_end(&mut bytes)
            .map_err(|e| CoreError::io(path, &e))?;
        if bytes.len() > MAX_ALLOC_BYTES {
            return Err(CoreError::value(format!(
                "{path} grew above {} while it was read",
                limits::limit_text()
            )));
        }
        Self::from_bytes(&bytes, path)
    }
}

/// Hints the CPU to fetch a record's cache lines (no effect off x86_64).
#[inline(always)]
fn prefetch_record(rec: &[u64]) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let mut i = 0;
        while i < rec.len() {
            // SAFETY: the pointer is inside `rec`; prefetching never faults.
            #[allow(unused_unsafe)]
            unsafe {
                _mm_prefetch(rec.as_ptr().add(i) as *const i8, _MM_HINT_T0)
            };
            i += 8;
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = rec;
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename, so a
/// crash never leaves a half-written file at `path`.
pub fn write_atomically(path: &str, bytes: &[u8]) -> CoreResult<()> {
    let tmp = format!("{path}.tmp-{}", std::process::id());
    let result = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(CoreError::io(path, &e));
    }
    Ok(())
}

fn choose_nearest<'m>(
    lo: Option<(i64, &'m Vec<u32>)>,
    hi: Option<(i64, &'m Vec<u32>)>,
    t: i64,
) -> Option<&'m Vec<u32>> {
    match (lo, hi) {
        (Some((a, va)), Some((b, vb))) => {
            if (t as i128 - a as i128) <= (b as i128 - t as i128) {
                Some(va)
            } else {
                Some(vb)
            }
        }
        (Some((_, v)), None) | (None, Some((_, v))) => Some(v),
        (None, None) => None,
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0u8; N];
        out.copy_from_slice(&self.bytes[self.pos..self.pos + N]);
        self.pos += N;
        out
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take())
    }
    fn i64(&mut self) -> i64 {
        i64::from_le_bytes(self.take())
    }
    fn f32(&mut self) -> f32 {
        f32::from_le_bytes(self.take())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn filled(capacity: usize, n: usize) -> ReplayStorage {
        let mut s = ReplayStorage::new(capacity, 2, 1, 0).unwrap();
        let obs: Vec<f32> = (0..n * 2).map(|v| v as f32).collect();
        let act: Vec<f32> = (0..n).map(|v| v as f32).collect();
        let rew = act.clone();
        let done = vec![0.0; n];
        let ep: Vec<i64> = (0..n as i64).map(|i| i / 10).collect();
        let t: Vec<i64> = (0..n as i64).map(|i| i % 10).collect();
        let task: Vec<i64> = (0..n as i64).map(|i| i % 2).collect();
        s.add(&Rows {
            obs: &obs,
            act: &act,
            rew: &rew,
            next_obs: &obs,
            done: &done,
            episode: &ep,
            t: &t,
            task: &task,
        })
        .unwrap();
        s
    }

    fn sample(s: &mut ReplayStorage, n: usize, sel: Selector) -> (Vec<f32>, Vec<i64>, Vec<i64>) {
        let (mut o, mut a, mut r, mut no, mut d) = (
            vec![0.0; n * 2],
            vec![0.0; n],
            vec![0.0; n],
            vec![0.0; n * 2],
            vec![0.0; n],
        );
        let (mut e, mut t, mut k) = (vec![0; n], vec![0; n], vec![0; n]);
        let mut out = RowsMut {
            obs: &mut o,
            act: &mut a,
            rew: &mut r,
            next_obs: &mut no,
            done: &mut d,
            episode: &mut e,
            t: &mut t,
            task: &mut k,
        };
        s.sample_into(sel, &mut out).unwrap();
        (a, t, k)
    }

    #[test]
    fn ring_overwrites_oldest() {
        let s = filled(5, 7);
        assert_eq!(s.len(), 5);
        assert_eq!(s.pos(), 2);
        // rows 5, 6 overwrote storage rows 0, 1
        let acts: Vec<f64> = (0..5).map(|r| s.row_values("act", r).unwrap()[0]).collect();
        assert_eq!(acts, [5.0, 6.0, 2.0, 3.0, 4.0]);
        let big = filled(3, 10);
        let acts: Vec<f64> = (0..3)
            .map(|r| big.row_values("act", r).unwrap()[0])
            .collect();
        assert_eq!(acts, [9.0, 7.0, 8.0]);
        assert_eq!(big.pos(), 1);
    }

    #[test]
    fn sampling_by_task_and_step() {
        let mut s = filled(100, 100);
        let (a, _, k) = sample(&mut s, 50, Selector::Task(1));
        assert!(k.iter().all(|&v| v == 1));
        assert!(a.iter().all(|&v| (v as i64) % 2 == 1));
        let (_, t, _) = sample(&mut s, 50, Selector::Aligned { t: 3, task: None });
        assert!(t.iter().all(|&v| v == 3));
        // no t = 42 stored: the nearest (9) is used
        let (_, t, _) = sample(
            &mut s,
            10,
            Selector::Aligned {
                t: 42,
                task: Some(0),
            },
        );
        assert!(t.iter().all(|&v| v == 8), "{t:?}");
        let (_, t, k) = sample(
            &mut s,
            10,
            Selector::Aligned {
                t: 3,
                task: Some(1),
            },
        );
        assert!(t.iter().all(|&v| v == 3) && k.iter().all(|&v| v == 1));
        assert!(s.sample_indices(3, Selector::Task(7)).is_err());
        assert!(s.sample_indices(0, Selector::All).is_err());
    }

    #[test]
    fn same_seed_same_samples() {
        let mut a = filled(100, 100);
        let mut b = filled(100, 100);
        assert_eq!(
            a.sample_indices(20, Selector::All).unwrap(),
            b.sample_indices(20, Selector::All).unwrap()
        );
    }

    #[test]
    fn empty_and_bad_rows() {
        let mut s = ReplayStorage::new(4, 2, 1, 0).unwrap();
        assert!(s.sample_indices(1, Selector::All).is_err());
        let err = s
            .add(&Rows {
                obs: &[0.0; 3],
                act: &[0.0],
                rew: &[0.0],
                next_obs: &[0.0; 2],
                done: &[0.0],
                episode: &[0],
                t: &[0],
                task: &[0],
            })
            .unwrap_err();
        assert!(err.to_string().contains("obs"));
        assert!(ReplayStorage::new(0, 1, 1, 0).is_err());
    }

    #[test]
    fn bytes_round_trip_and_corruption() {
        let mut s = filled(8, 11);
        let bytes = s.to_bytes().unwrap();
        let mut r = ReplayStorage::from_bytes(&bytes, "mem").unwrap();
        assert_eq!(r.data, s.data);
        assert_eq!(r.pos(), s.pos());
        assert_eq!(
            r.sample_indices(5, Selector::All).unwrap(),
            s.sample_indices(5, Selector::All).unwrap()
        );
        assert!(ReplayStorage::from_bytes(&bytes[..bytes.len() - 3], "mem").is_err());
        let mut bad = bytes.clone();
        let k = bad.len() / 2;
        bad[k] ^= 0xFF;
        assert!(ReplayStorage::from_bytes(&bad, "mem")
            .unwrap_err()
            .to_string()
            .contains("checksum"));
        assert!(ReplayStorage::from_bytes(b"PK\x03\x04 not a buffer", "mem")
            .unwrap_err()
            .to_string()
            .contains("not a dtail"));
    }
    #[test]
    fn sizes_from_the_caller_are_bounded() {
        let mut s = filled(8, 8);
        for n in [1usize << 40, 1 << 62, usize::MAX] {
            let err = s.sample_indices(n, Selector::All).unwrap_err();
            assert!(matches!(err, CoreError::Value(_)));
            let msg = err.to_string();
            assert!(
                msg.contains("batch_size") && msg.contains("MAX_ALLOC_BYTES"),
                "{msg}"
            );
            assert!(s
                .sample_indices(n, Selector::Aligned { t: 0, task: None })
                .is_err());
        }
        let err = ReplayStorage::new(u32::MAX as usize, 1 << 20, 1, 0).unwrap_err();
        assert!(err.to_string().contains("MAX_ALLOC_BYTES"), "{err}");
        let err = ReplayStorage::new(4, crate::limits::MAX_DIM + 1, 1, 0).unwrap_err();
        assert!(err.to_string().contains("MAX_DIM"), "{err}");
        assert!(ReplayStorage::new(4, usize::MAX, usize::MAX, 0).is_err());
        assert!(s.row_values("obs", 8).is_err());
    }

    /// A header (with a valid checksum) that claims a huge capacity or dims.
    fn forged(capacity: u64, obs_dim: u64, act_dim: u64) -> Vec<u8> {
        let mut b = Vec::new();
        b.extend_from_slice(MAGIC);
        b.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        for v in [capacity, obs_dim, act_dim, 0, 0] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        for v in [1u64, 2, 3, 4] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        let crc = crc32fast::hash(&b);
        b.extend_from_slice(&crc.to_le_bytes());
        b
    }

    #[test]
    fn forged_headers_are_refused_before_allocating() {
        for (c, o, a) in [
            (u32::MAX as u64, 1 << 20, 1),
            (4, u64::MAX, 1),
            (4, 1, u64::MAX),
            (u64::MAX, 1, 1),
            (4, u64::MAX / 2, u64::MAX / 2),
        ] {
            let err = ReplayStorage::from_bytes(&forged(c, o, a), "forged.rb").unwrap_err();
            assert!(matches!(err, CoreError::Value(_)), "{err:?}");
            assert!(err.to_string().contains("forged.rb"), "{err}");
        }
        assert!(ReplayStorage::from_bytes(&forged(4, 2, 1), "ok.rb").is_ok());
    }
}
