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
mod supervise;
mod watchdog;

use clap::Parser;

#[global_allocator]
static ALLOC: alloc_count::Counting = alloc_count::Counting;

fn main() {
    tracing_subscriber::fmt()
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_writer(std::io::stderr)
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .init();
    let args = cli::Args::parse();
    let r = args.settings().and_then(|s| {
        if args.check_config {
            check::check_config(&s)
        } else {
            let fault = args
                .fault_learner
                .as_deref()
                .map(daemon::LearnerFault::parse)
                .transpose()?;
            run::run(s, args.stall_after()?, fault)
        }
    });
    if let Err(e) = r {
        eprintln!("babbled: {e:#}");
        std::process::exit(1);
    }
}
