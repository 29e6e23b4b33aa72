//! A stop requested by a signal: long IPC waits of this crate give up on it.

static STOP: std::sync::OnceLock<std::sync::Arc<std::sync::atomic::AtomicBool>> =
    std::sync::OnceLock::new();

/// Makes this process's waits in [`node`](crate::services::node) (for objects other processes are
/// creating) and in service repair give up once `flag` is set: a program
/// passes its SIGTERM/SIGINT flag, so that a stop is not held up by them.
pub fn give_up_when(flag: std::sync::Arc<std::sync::atomic::AtomicBool>) {
    let _ = STOP.set(flag);
}

/// The flag of [`give_up_when`] is set.
pub fn stop_requested() -> bool {
    STOP.get()
        .is_some_and(|f| f.load(std::sync::atomic::Ordering::Relaxed))
}

/// What [`node`](crate::services::node) and the service openers return when they gave up for a stop.
pub const STOPPED: &str = "stopped (signal) while setting up IPC";
