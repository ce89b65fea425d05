//! The signals that stop a run: the first asks it to finish its step and record how it ended,
//! a second ends the process at once, saying what is so at that moment.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The signal that asked the run to stop (0: none), set by the handlers [`watch_signals`]
/// installs.
pub(super) fn stop_signal() -> &'static Arc<AtomicUsize> {
    static SIGNAL: std::sync::OnceLock<Arc<AtomicUsize>> = std::sync::OnceLock::new();
    SIGNAL.get_or_init(Default::default)
}

/// What a second signal says as it ends the process: what is so at that moment, whether
/// run.json has its ending yet (`recorded`) and which unfinished outputs were `removed`.
pub(super) fn second_signal(recorded: bool, removed: &[std::path::PathBuf]) -> String {
    let mut words = "sph2d: a second signal: stopped at once".to_string();
    if !recorded {
        words += ", without finishing the step (run.json, if any, still says running)";
    }
    for path in removed {
        words += &format!("; the unfinished {} was removed", path.display());
    }
    words
}

/// What the first signal says at once, while the step it stops after runs on (a step can take
/// seconds; the leading newline keeps it off a progress bar's line).
const FIRST_SIGNAL: &str = "\nsph2d: stopping after this step (a second signal stops at once)";

/// SIGINT, SIGTERM and SIGHUP all stop the run after its current step, keep what it wrote and
/// exit with 128 + the signal's number. A second one ends the process at once, saying so, with
/// the same status, removing the temporary files of the outputs being written.
pub(super) fn watch_signals() {
    static INSTALLED: std::sync::Once = std::sync::Once::new();
    INSTALLED.call_once(|| {
        use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
        for signal in [SIGINT, SIGTERM, SIGHUP] {
            let _ =
                signal_hook::flag::register_usize(signal, stop_signal().clone(), signal as usize);
        }
        // The words and the second signal's exit run on a thread of their own, outside the
        // handler, so they may lock, allocate and remove files.
        let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
            return;
        };
        let _ = std::thread::Builder::new()
            .name("signals".into())
            .spawn(move || {
                let mut seen = false;
                for signal in signals.forever() {
                    if seen {
                        let removed = crate::io::remove_live_temporaries();
                        let recorded = crate::io::run_recorded().load(Ordering::SeqCst);
                        eprintln!("{}", second_signal(recorded, &removed));
                        // SAFETY: _exit(2) ends the process without running destructors,
                        // which is what a second signal asks for.
                        unsafe { libc::_exit(128 + signal) };
                    }
                    seen = true;
                    eprintln!("{FIRST_SIGNAL}");
                }
            });
    });
}

pub(super) fn signal_name(signal: i32) -> String {
    match signal {
        signal_hook::consts::SIGINT => "SIGINT".into(),
        signal_hook::consts::SIGTERM => "SIGTERM".into(),
        signal_hook::consts::SIGHUP => "SIGHUP".into(),
        n => format!("signal {n}"),
    }
}

#[cfg(test)]
mod test {
    use super::second_signal;

    #[test]
    fn the_second_signal_says_what_is_so_when_it_comes() {
        // It said run.json still said running and the GIF was lost, also once run.json said
        // interrupted and the GIF was whole.
        let during = second_signal(false, &["/r/.anim.gif.x1.sph2d-tmp".into()]);
        assert!(during.contains("still says running"), "{during}");
        assert!(
            during.contains("unfinished /r/.anim.gif.x1.sph2d-tmp"),
            "{during}"
        );
        let after = second_signal(true, &[]);
        assert_eq!(after, "sph2d: a second signal: stopped at once");
    }
}
