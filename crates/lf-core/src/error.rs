//! The one error type of the core: invalid parameters and states the laws refuse.

use core::fmt;

/// Why a constructor or a control law refused its input.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Error {
    /// A NaN or infinite value; names the quantity.
    NonFinite(&'static str),
    /// A gain, length, period or limit that must be strictly positive was not; names it.
    NotPositive(&'static str),
    /// The robots are closer than the follower's minimum distance (`B` of eq. (5) is singular
    /// at `d = 0` and the law's gain grows like `1/d`). Both in metres.
    TooClose {
        /// Measured leader-follower distance, m.
        distance: f64,
        /// Configured minimum distance, m.
        minimum: f64,
    },
    /// A formation tree whose robot `robot` names a parent that does not come before it
    /// (docs/formations.md indexes robots so that `p(i) < i`; a self-loop is `parent == robot`).
    ParentNotBefore {
        /// The follower's index.
        robot: usize,
        /// The parent index it gave.
        parent: usize,
    },
    /// A parameter outside its range, or a caller buffer too small: says which and why.
    Invalid(&'static str),
    /// A caller slice of the wrong length; names it.
    WrongLength {
        /// Which slice.
        what: &'static str,
        /// The length the formation needs.
        expected: usize,
        /// The length given.
        got: usize,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::NonFinite(what) => write!(f, "{what} is not finite"),
            Error::NotPositive(what) => write!(f, "{what} must be positive"),
            Error::Invalid(what) => write!(f, "{what}"),
            Error::TooClose { distance, minimum } => write!(
                f,
                "robots are {distance} m apart, closer than the minimum distance {minimum} m"
            ),
            Error::ParentNotBefore { robot, parent } => write!(
                f,
                "robot {robot} follows robot {parent}: a parent must have a smaller index"
            ),
            Error::WrongLength {
                what,
                expected,
                got,
            } => write!(
                f,
                "{what} has {got} entries, the formation needs {expected}"
            ),
        }
    }
}

impl core::error::Error for Error {}

/// `Ok(x)` if `x` is finite, else [`Error::NonFinite`] naming it.
pub(crate) fn finite<T: crate::Real>(x: T, what: &'static str) -> Result<T, Error> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(Error::NonFinite(what))
    }
}

/// `Ok(x)` if `x` is finite and `> 0`, else the matching error naming it.
pub(crate) fn positive<T: crate::Real>(x: T, what: &'static str) -> Result<T, Error> {
    if finite(x, what)? > T::zero() {
        Ok(x)
    } else {
        Err(Error::NotPositive(what))
    }
}
