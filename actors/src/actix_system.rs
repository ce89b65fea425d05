//! An actix `System` on a thread of its own, with its arbiters, for the fork-join pool (the
//! mesh makes its `System` on the caller's thread instead, which hosts peer 0).

use actix::prelude::*;
use std::thread::JoinHandle;

/// Starts a system on a thread named `name` with `arbiters` arbiters; `start` runs inside the
/// system (to start actors on them) and what it returns comes back with the system's handle.
/// When the system is stopped, every arbiter is stopped and joined, then the thread ends.
pub(crate) fn spawn<T: Send + 'static>(
    name: &str,
    arbiters: usize,
    start: impl FnOnce(&[Arbiter]) -> T + Send + 'static,
) -> std::io::Result<(T, System, JoinHandle<()>)> {
    let (tx, rx) = std::sync::mpsc::channel();
    let thread = std::thread::Builder::new()
        .name(name.into())
        .spawn(move || {
            let system = System::new();
            let arbiters: Vec<Arbiter> = (0..arbiters).map(|_| Arbiter::new()).collect();
            let value = system.block_on(async { start(&arbiters) });
            let _ = tx.send((value, System::current()));
            let _ = system.run();
            for arbiter in &arbiters {
                arbiter.stop();
            }
            for arbiter in arbiters {
                let _ = arbiter.join();
            }
        })?;
    let (value, system) = rx
        .recv()
        .map_err(|_| std::io::Error::other("the actix system thread did not start"))?;
    Ok((value, system, thread))
}
