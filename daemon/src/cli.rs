//! babbled's command line: the settings flags (declared with the file's
//! keys in [`crate::config::Options`]), `--config`, `--check-config` and
//! the hidden fault-injection flags of the tests.

use crate::config::{Options, Settings};
use anyhow::{anyhow, Context, Result};
use clap::Parser;
use std::path::PathBuf;
use std::time::Duration;

#[derive(Parser, Debug)]
#[command(
    name = "babbled",
    version,
    about = "babble daemon: online goal-babbling learner driving a robot over iceoryx2",
    after_help = "Settings come from the command line, then the --config file, then the defaults; deploy/etc/babble/babbled.toml documents every key."
)]
pub struct Args {
    /// Configuration file (TOML; see deploy/etc/babble/babbled.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Check the configuration (and the scenario it names) and exit.
    #[arg(long)]
    pub check_config: bool,
    #[command(flatten)]
    pub options: Options,
    /// Testing only: the control loop stops cycling this many seconds after
    /// it starts (proves that the systemd watchdog trips).
    #[arg(long, hide = true)]
    pub fault_stall_after_s: Option<f64>,
    /// Testing only: the learner thread blocks for good this many seconds
    /// after learning starts, deaf to signals (proves the stall report
    /// and the stop deadline).
    #[arg(long, hide = true)]
    pub fault_hang_after_s: Option<f64>,
    /// Testing only: corrupt the learner's commands before the safety
    /// layer (`explode`: ×1000; `nan:N`: a NaN once N samples were taken).
    #[arg(long, hide = true)]
    pub fault_learner: Option<String>,
}

impl Args {
    /// The resolved settings: these flags over the `--config` file over
    /// the defaults.
    pub fn settings(&self) -> Result<Settings> {
        let file = match &self.config {
            Some(p) => Options::load(p)?,
            None => Options::default(),
        };
        let s = Settings::resolve(
            &self.options,
            &file,
            std::env::var_os("STATE_DIRECTORY")
                // systemd may list several, separated by ':'
                .and_then(|v| {
                    v.to_str()
                        .and_then(|v| v.split(':').next())
                        .map(PathBuf::from)
                }),
        );
        match &self.config {
            Some(p) => s.with_context(|| format!("configuration {}", p.display())),
            None => s,
        }
    }

    /// `--fault-hang-after-s` as a duration.
    pub fn hang_after(&self) -> Result<Option<Duration>> {
        self.fault_hang_after_s
            .map(|s| {
                Duration::try_from_secs_f64(s)
                    .map_err(|_| anyhow!("--fault-hang-after-s {s}: must be >= 0 seconds"))
            })
            .transpose()
    }

    /// `--fault-stall-after-s` as a duration.
    pub fn stall_after(&self) -> Result<Option<Duration>> {
        self.fault_stall_after_s
            .map(|s| {
                Duration::try_from_secs_f64(s)
                    .map_err(|_| anyhow!("--fault-stall-after-s {s}: must be >= 0 seconds"))
            })
            .transpose()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(args: &[&str]) -> Args {
        Args::try_parse_from(std::iter::once("babbled").chain(args.iter().copied())).unwrap()
    }

    /// The switch-like flags set their file key; a flag wins over the file.
    #[test]
    fn flags_are_the_file_keys() {
        let a = parse(&["--lockstep", "--sim", "--mlockall", "--settle-tol", "0.01"]);
        assert_eq!(a.options.mode, Some(crate::config::Mode::Lockstep));
        assert_eq!(a.options.spawn_sim, Some(true));
        assert_eq!(a.options.mlockall, Some(true));
        assert_eq!(a.options.settle_tol_rad, Some(0.01));
        let none = parse(&[]);
        assert_eq!(none.options, Options::default());
        let file: Options =
            toml::from_str("mode = \"realtime\"\nrate_hz = 50.0\nprefix = \"f\"").unwrap();
        let merged = parse(&["--lockstep", "--rate-hz", "20"])
            .options
            .over(&file);
        assert_eq!(merged.mode, Some(crate::config::Mode::Lockstep));
        assert_eq!(merged.rate_hz, Some(20.0));
        assert_eq!(merged.prefix.as_deref(), Some("f"));
    }
}
