//! The allocation limits of the Rust core.
//!
//! Every entry computes what a call would allocate from its arguments before allocating
//! it, with checked arithmetic, and refuses sizes above [`MAX_ALLOC_BYTES`] (or a
//! dimension above [`MAX_DIM`]) with a [`CoreError::Value`] that names the argument and the
//! limit. Below the limit, buffers whose size comes from the caller are reserved with
//! `try_reserve_exact`, so a failed allocation is a [`CoreError::Memory`] (Python's
//! `MemoryError`) instead of an abort of the process.

use crate::error::{CoreError, CoreResult};

/// The most bytes one call allocates: a sample's output arrays, a loss gradient, a replay
/// buffer's storage, a buffer file read from disk (16 GiB).
pub const MAX_ALLOC_BYTES: usize = 1 << 34;

/// The largest state / action / feature dimension a buffer, a layout or running statistics
/// accept (2^24 = 16,777,216 values per row).
pub const MAX_DIM: usize = 1 << 24;

/// `bytes` in the largest binary unit that keeps it ≥ 1, e.g. "16 GiB", "1.5 TiB".
pub fn human_bytes(bytes: u128) -> String {
    const UNITS: [&str; 7] = ["bytes", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut v = bytes as f64;
    let mut k = 0;
    while v >= 1024.0 && k + 1 < UNITS.len() {
        v /= 1024.0;
        k += 1;
    }
    if k == 0 {
        format!("{bytes} bytes")
    } else if v.fract() == 0.0 {
        format!("{v:.0} {}", UNITS[k])
    } else {
        format!("{v:.1} {}", UNITS[k])
    }
}

/// The text every over-limit error ends with.
pub fn limit_text() -> String {
    format!(
        "dtail's per-call allocation limit MAX_ALLOC_BYTES = {MAX_ALLOC_BYTES} bytes ({})",
        human_bytes(MAX_ALLOC_BYTES as u128)
    )
}

/// Checks that `count` items of `item_bytes` bytes each fit the limit and returns the
/// bytes. `what` names the argument that sets `count` and what it sizes, e.g.
/// `"batch_size 1099511627776 (the sampled rows)"`.
pub fn check_bytes(what: &str, count: u128, item_bytes: u128) -> CoreResult<usize> {
    let total = count.saturating_mul(item_bytes);
    if total > MAX_ALLOC_BYTES as u128 {
        return Err(CoreError::value(format!(
            "{what} would allocate {} ({count} × {item_bytes} bytes), above {}",
            human_bytes(total),
            limit_text()
        )));
    }
    Ok(total as usize)
}

/// Checks a dimension `value` of argument `name` against `1..=MAX_DIM`.
pub fn check_dim(name: &str, value: usize) -> CoreResult<usize> {
    if value == 0 || value > MAX_DIM {
        return Err(CoreError::value(format!(
            "{name} must be in [1, {MAX_DIM}] (dtail's MAX_DIM), got {value}"
        )));
    }
    Ok(value)
}

/// A vector of `n` copies of `value`, after checking the limit (`what` names the argument
/// that sets `n`); a failed allocation below the limit is a [`CoreError::Memory`].
pub fn try_vec<T: Clone>(what: &str, n: usize, value: T) -> CoreResult<Vec<T>> {
    check_bytes(what, n as u128, std::mem::size_of::<T>().max(1) as u128)?;
    let mut v: Vec<T> = Vec::new();
    v.try_reserve_exact(n).map_err(|e| {
        CoreError::Memory(format!(
            "{what}: could not allocate {} ({e})",
            human_bytes((n as u128) * std::mem::size_of::<T>() as u128)
        ))
    })?;
    v.resize(n, value);
    Ok(v)
}

/// An empty vector with room for `n` items (limit checked as in [`try_vec`]).
pub fn try_with_capacity<T>(what: &str, n: usize) -> CoreResult<Vec<T>> {
    check_bytes(what, n as u128, std::mem::size_of::<T>().max(1) as u128)?;
    let mut v: Vec<T> = Vec::new();
    v.try_reserve_exact(n).map_err(|e| {
        CoreError::Memory(format!(
            "{what}: could not allocate {} ({e})",
            human_bytes((n as u128) * std::mem::size_of::<T>() as u128)
        ))
    })?;
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn human_bytes_reads_well() {
        assert_eq!(human_bytes(12), "12 bytes");
        assert_eq!(human_bytes(1 << 34), "16 GiB");
        assert_eq!(human_bytes(3 << 39), "1.5 TiB");
        assert!(human_bytes(u128::MAX).ends_with(" EiB"));
    }

    #[test]
    fn over_the_limit_is_a_value_error_naming_it() {
        let err = check_bytes("batch_size 1099511627776", 1 << 40, 60).unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, CoreError::Value(_)));
        assert!(msg.contains("batch_size 1099511627776"), "{msg}");
        assert!(msg.contains("MAX_ALLOC_BYTES"), "{msg}");
        // overflowing products saturate instead of wrapping to something small
        assert!(check_bytes("n", u128::MAX, 2).is_err());
        assert!(try_vec::<u64>("n", usize::MAX, 0).is_err());
        assert!(try_with_capacity::<u64>("n", usize::MAX / 8 + 1).is_err());
        assert_eq!(try_vec("n", 3, 7u8).unwrap(), vec![7, 7, 7]);
    }

    #[test]
    fn dims_are_bounded() {
        assert!(check_dim("obs_dim", 0).is_err());
        assert!(check_dim("obs_dim", MAX_DIM + 1)
            .unwrap_err()
            .to_string()
            .contains("MAX_DIM"));
        assert_eq!(check_dim("obs_dim", 7).unwrap(), 7);
    }
}
