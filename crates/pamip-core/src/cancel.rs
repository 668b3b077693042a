//! Cancelling a run from another thread (a binding's Ctrl-C): the least-squares solvers check a
//! [`Cancel`] token at every iteration, the pipeline between its stages, and a cancelled run
//! stops with [`Error::Cancelled`], writing nothing.
//!
//! A token is a plain id (`Copy`, so that `SolveOptions` stays `Copy`); the [`CancelSource`]
//! that made it cancels it, and forgets it when dropped. Ids are never reused, so a token that
//! outlives its source can never see another run's cancellation. While nothing is cancelled a
//! check is one atomic load.
//!
//! ```
//! use pamip_core::cancel::CancelSource;
//! let source = CancelSource::new();
//! let token = source.token();
//! assert!(token.check().is_ok());
//! source.cancel();
//! assert!(token.is_cancelled());
//! drop(source);
//! assert!(!token.is_cancelled());
//! ```

use std::collections::BTreeSet;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::Mutex;

use crate::error::{Error, Result};

/// A cancellation token; the default one is never cancelled.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Cancel(u64);

/// Makes a token and cancels it.
#[derive(Debug)]
pub struct CancelSource {
    id: u64,
}

static NEXT_ID: AtomicU64 = AtomicU64::new(1);
/// The ids cancelled whose sources are alive, and how many there are (the lock-free fast path).
static CANCELLED: Mutex<BTreeSet<u64>> = Mutex::new(BTreeSet::new());
static PENDING: AtomicUsize = AtomicUsize::new(0);

fn cancelled() -> std::sync::MutexGuard<'static, BTreeSet<u64>> {
    CANCELLED.lock().unwrap_or_else(|p| p.into_inner())
}

impl Cancel {
    /// A token that is never cancelled.
    pub const NEVER: Cancel = Cancel(0);

    /// Whether the token's source has cancelled it.
    pub fn is_cancelled(self) -> bool {
        self.0 != 0 && PENDING.load(Ordering::Acquire) != 0 && cancelled().contains(&self.0)
    }

    /// [`Error::Cancelled`] once the token is cancelled.
    pub fn check(self) -> Result<()> {
        if self.is_cancelled() {
            Err(Error::Cancelled)
        } else {
            Ok(())
        }
    }
}

impl CancelSource {
    pub fn new() -> Self {
        CancelSource {
            id: NEXT_ID.fetch_add(1, Ordering::Relaxed),
        }
    }

    /// The token to hand to a run (in `SolveOptions::cancel`).
    pub fn token(&self) -> Cancel {
        Cancel(self.id)
    }

    /// Cancels the token (idempotent); callable from any thread.
    pub fn cancel(&self) {
        if cancelled().insert(self.id) {
            PENDING.fetch_add(1, Ordering::Release);
        }
    }
}

impl Default for CancelSource {
    fn default() -> Self {
        Self::new()
    }
}

impl Drop for CancelSource {
    fn drop(&mut self) {
        if cancelled().remove(&self.id) {
            PENDING.fetch_sub(1, Ordering::Release);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_are_independent() {
        let (a, b) = (CancelSource::new(), CancelSource::new());
        a.cancel();
        a.cancel();
        assert!(a.token().is_cancelled());
        assert!(!b.token().is_cancelled());
        assert!(!Cancel::NEVER.is_cancelled());
        assert!(matches!(a.token().check(), Err(Error::Cancelled)));
        let stale = a.token();
        drop(a);
        assert!(!stale.is_cancelled());
        // A fresh source never reuses the id of a dropped one.
        assert_ne!(CancelSource::new().token(), stale);
    }
}
