//! Range checks that name the parameter, the value and the allowed range.

use crate::{Error, Result};

fn out(name: &'static str, value: f64, allowed: &str) -> Error {
    Error::OutOfRange {
        name,
        value,
        allowed: allowed.to_string(),
    }
}

/// `lo < v <= hi`, finite.
pub(crate) fn open_closed(name: &'static str, v: f64, lo: f64, hi: f64) -> Result<f64> {
    if v.is_finite() && v > lo && v <= hi {
        Ok(v)
    } else {
        Err(out(name, v, &format!("({lo}, {hi}]")))
    }
}

/// `lo <= v <= hi`, finite.
pub(crate) fn closed(name: &'static str, v: f64, lo: f64, hi: f64) -> Result<f64> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(v)
    } else {
        Err(out(name, v, &format!("[{lo}, {hi}]")))
    }
}

/// `lo < v < hi`, finite.
pub(crate) fn open(name: &'static str, v: f64, lo: f64, hi: f64) -> Result<f64> {
    if v.is_finite() && v > lo && v < hi {
        Ok(v)
    } else {
        Err(out(name, v, &format!("({lo}, {hi})")))
    }
}

/// `v > 0`, finite.
pub(crate) fn positive(name: &'static str, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(out(name, v, "a finite number > 0"))
    }
}

/// `v >= 0`, finite.
pub(crate) fn non_negative(name: &'static str, v: f64) -> Result<f64> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(out(name, v, "a finite number >= 0"))
    }
}
