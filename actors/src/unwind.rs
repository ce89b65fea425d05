//! Panics are carried across threads on purpose: a worker that panics must not take its thread
//! (and the coordinator waiting on it) down with it, but turn into an answer that names it.

use std::panic::{AssertUnwindSafe, catch_unwind};

/// Runs `f`, turning a panic into its message.
pub fn catch<R>(f: impl FnOnce() -> R) -> Result<R, String> {
    // The batch and the shared input are dropped right after a panic and never observed again,
    // so no broken invariant can leak out: asserting unwind safety is sound here.
    catch_unwind(AssertUnwindSafe(f)).map_err(|payload| {
        payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a panic with a non-string payload".to_string())
    })
}
