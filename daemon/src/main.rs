//! babbled: the babble daemon. Hosts the learner, drives the robot over
//! iceoryx2 (lockstep, or a fixed-rate real-time control loop), serves
//! IK/FK/demo/control queries and publishes status.
//!
//! Start at [`run::run`]: it connects the robot ([`robot::RobotLink`],
//! [`realtime`] or [`lockstep`]), builds or recovers the learner
//! ([`startup`], [`recovery`]), starts the query thread ([`queries`]) and
//! hands the learning to [`daemon::Daemon`] and its [`session::Session`].
//! Settings are [`config::Options`] (flags and file) resolved into
//! [`config::Settings`]. docs/architecture.md draws the threads.

mod alloc_count;
mod check;
mod checkpoint;
mod cli;
mod config;
mod daemon;
mod health;
mod histogram;
mod journal;
mod learner;
mod lockstep;
mod loopstats;
mod queries;
mod realtime;
mod recovery;
mod replay;
mod robot;
mod run;
mod safety;
mod session;
mod startup;
mod status;
mod stop;
mod supervise;
mod watchdog;

use clap::Parser;

#[global_allocator]
static ALLOC: alloc_count::Counting = alloc_count::Counting;

fn main() {
    // First thing, so that a SIGTERM during start-up is a clean stop.
    // `stop` also ends the daemon's threads on an orderly stop
    // (--max-epochs); `signalled` is the signal alone (the stop deadline).
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let signalled = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        for flag in [&stop, &signalled] {
            if let Err(e) = signal_hook::flag::register(sig, flag.clone()) {
                eprintln!("babbled: cannot handle signal {sig}: {e}");
                std::process::exit(1);
            }
        }
    }
    babble_protocol::services::give_up_when(stop.clone());
    tracing_subscriber::fmt()
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_writer(std::io::stderr)
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .init();
    // Detached: it holds no IPC resources and ends with the process.
    let _ = babble_protocol::repair::spawn_janitor();
    let args = cli::Args::parse();
    let r = args.settings().and_then(|s| {
        if args.check_config {
            check::check_config(&s)
        } else {
            let faults = run::Faults {
                stall_after: args.stall_after()?,
                hang_after: args.hang_after()?,
                learner: args
                    .fault_learner
                    .as_deref()
                    .map(daemon::LearnerFault::parse)
                    .transpose()?,
            };
            run::run(s, stop.clone(), signalled.clone(), faults)
        }
    });
    if let Err(e) = r {
        if let Some(s) = e.downcast_ref::<stop::Stopped>() {
            tracing::info!("{s}");
            return;
        }
        // A signal during start-up interrupts what was under way (a wait
        // in IPC set-up, an open): a requested stop, not a failure.
        if signalled.load(std::sync::atomic::Ordering::Relaxed) {
            tracing::info!("stopped (signal) during start-up: {e:#}");
            return;
        }
        eprintln!("babbled: {e:#}");
        std::process::exit(1);
    }
}
