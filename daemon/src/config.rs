//! babbled's settings: command-line flags over a TOML configuration file
//! (`--config`, e.g. `/etc/babble/babbled.toml`) over built-in defaults.
//! `deploy/etc/babble/babbled.toml` documents every key with its unit and
//! default. One function, [`Settings::resolve`], checks every value.

use anyhow::{bail, Context, Result};
use serde::Deserialize;
use std::path::{Path, PathBuf};

pub const DEFAULT_PREFIX: &str = "babble";
pub const DEFAULT_RATE_HZ: f64 = 100.0;
pub const DEFAULT_SETTLE_TOL_RAD: f64 = 2e-3;
pub const DEFAULT_DWELL_S: f64 = 0.05;
pub const DEFAULT_CONNECT_TIMEOUT_S: f64 = 10.0;
/// The sample log's fsync bounds: a power cut loses at most 50 ms or 1000
/// records (a robot's sample takes longer than 50 ms, so there every
/// record is fsynced as it is written; a lockstep run syncs in groups).
pub const DEFAULT_LOG_FSYNC_EVERY: u32 = 1000;
pub const DEFAULT_LOG_FSYNC_MS: u64 = 50;

/// How the daemon drives the robot.
#[derive(Deserialize, Debug, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Fixed-rate control loop (`rate_hz`): what runs beside a robot.
    Realtime,
    /// One command, one state, as fast as the robot answers (sim only).
    Lockstep,
}

/// The configuration file as written. Every key is optional; unknown keys
/// are errors (a misspelt key must not be silently ignored).
#[derive(Deserialize, Debug, Default)]
#[serde(deny_unknown_fields)]
pub struct FileConfig {
    /// Relative paths are relative to the configuration file's directory.
    pub scenario: Option<PathBuf>,
    pub prefix: Option<String>,
    pub state_dir: Option<PathBuf>,
    pub mode: Option<Mode>,
    pub rate_hz: Option<f64>,
    pub rt_priority: Option<i32>,
    pub loop_spin_us: Option<u64>,
    pub mlockall: Option<bool>,
    pub settle_tol_rad: Option<f64>,
    pub dwell_s: Option<f64>,
    pub connect_timeout_s: Option<f64>,
    pub max_epochs: Option<u64>,
    pub spawn_sim: Option<bool>,
    pub status_out: Option<PathBuf>,
    pub log_fsync_every: Option<u32>,
    pub log_fsync_ms: Option<u64>,
}

impl FileConfig {
    pub fn load(path: &Path) -> Result<FileConfig> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading configuration {}", path.display()))?;
        let mut c: FileConfig = toml::from_str(&text).with_context(|| {
            format!(
                "{}: not a valid babbled configuration (every key is listed in deploy/etc/babble/babbled.toml)",
                path.display()
            )
        })?;
        let base = path.parent().unwrap_or(Path::new("."));
        for p in [&mut c.scenario, &mut c.state_dir, &mut c.status_out]
            .into_iter()
            .flatten()
        {
            if p.is_relative() {
                *p = base.join(&*p);
            }
        }
        Ok(c)
    }
}

/// The same settings from the command line (`None` / `false` = not given).
#[derive(Debug, Default)]
pub struct CliSettings {
    pub scenario: Option<PathBuf>,
    pub prefix: Option<String>,
    pub state_dir: Option<PathBuf>,
    pub lockstep: bool,
    pub rate_hz: Option<f64>,
    pub rt_priority: Option<i32>,
    pub loop_spin_us: Option<u64>,
    pub mlockall: bool,
    pub settle_tol: Option<f64>,
    pub dwell_s: Option<f64>,
    pub connect_timeout_s: Option<f64>,
    pub max_epochs: Option<u64>,
    pub sim: bool,
    pub status_out: Option<PathBuf>,
    pub log_fsync_every: Option<u32>,
    pub log_fsync_ms: Option<u64>,
}

/// Resolved, checked settings.
#[derive(Debug, Clone)]
pub struct Settings {
    pub scenario: PathBuf,
    pub prefix: String,
    pub state_dir: PathBuf,
    pub lockstep: bool,
    pub rate_hz: f64,
    pub rt_priority: Option<i32>,
    /// The loop wakes this long before each deadline and polls the clock
    /// for the rest (µs; 0: it sleeps to the deadline).
    pub loop_spin_us: u64,
    pub mlockall: bool,
    /// Settled when every joint is within this of its target (rad).
    pub settle_tol: f64,
    /// ...for this long (s).
    pub dwell_s: f64,
    pub connect_timeout_s: f64,
    pub max_epochs: Option<u64>,
    pub sim: bool,
    pub status_out: Option<PathBuf>,
    /// fsync the sample log after this many records...
    pub log_fsync_every: u32,
    /// ...or once the last fsync is this old (ms; 0: every record).
    pub log_fsync_ms: u64,
}

impl Settings {
    pub fn sync_policy(&self) -> crate::journal::SyncPolicy {
        crate::journal::SyncPolicy {
            every: self.log_fsync_every,
            interval: std::time::Duration::from_millis(self.log_fsync_ms),
        }
    }

    /// Command line over file over defaults. `state_directory` is systemd's
    /// `$STATE_DIRECTORY` (from `StateDirectory=`), used when neither names
    /// a state directory.
    pub fn resolve(
        cli: CliSettings,
        file: FileConfig,
        state_directory: Option<PathBuf>,
    ) -> Result<Settings> {
        let scenario = cli.scenario.or(file.scenario).context(
            "no scenario: pass --scenario FILE or set `scenario = \"…\"` in the --config file",
        )?;
        let state_dir = cli
            .state_dir
            .or(file.state_dir)
            .or(state_directory)
            .context("no state directory: pass --state-dir DIR, set `state_dir` in the --config file, or run under systemd with StateDirectory=")?;
        let lockstep = cli.lockstep || file.mode == Some(Mode::Lockstep);
        let s = Settings {
            scenario,
            prefix: cli
                .prefix
                .or(file.prefix)
                .unwrap_or_else(|| DEFAULT_PREFIX.into()),
            state_dir,
            lockstep,
            rate_hz: cli.rate_hz.or(file.rate_hz).unwrap_or(DEFAULT_RATE_HZ),
            rt_priority: cli.rt_priority.or(file.rt_priority),
            loop_spin_us: cli.loop_spin_us.or(file.loop_spin_us).unwrap_or(0),
            mlockall: cli.mlockall || file.mlockall.unwrap_or(false),
            settle_tol: cli
                .settle_tol
                .or(file.settle_tol_rad)
                .unwrap_or(DEFAULT_SETTLE_TOL_RAD),
            dwell_s: cli.dwell_s.or(file.dwell_s).unwrap_or(DEFAULT_DWELL_S),
            connect_timeout_s: cli
                .connect_timeout_s
                .or(file.connect_timeout_s)
                .unwrap_or(DEFAULT_CONNECT_TIMEOUT_S),
            max_epochs: cli.max_epochs.or(file.max_epochs),
            sim: cli.sim || file.spawn_sim.unwrap_or(false),
            status_out: cli.status_out.or(file.status_out),
            log_fsync_every: cli
                .log_fsync_every
                .or(file.log_fsync_every)
                .unwrap_or(DEFAULT_LOG_FSYNC_EVERY),
            log_fsync_ms: cli
                .log_fsync_ms
                .or(file.log_fsync_ms)
                .unwrap_or(DEFAULT_LOG_FSYNC_MS),
        };
        s.check()?;
        Ok(s)
    }

    fn check(&self) -> Result<()> {
        babble_protocol::services::name(&self.prefix, "status")
            .map_err(|e| anyhow::anyhow!("prefix {:?}: {e}", self.prefix))?;
        if self.prefix.is_empty() || self.prefix.contains('/') {
            bail!(
                "prefix {:?}: must be a non-empty name without '/'",
                self.prefix
            );
        }
        if !self.lockstep && !(self.rate_hz > 0.0 && self.rate_hz <= 10_000.0) {
            bail!("rate_hz {}: must lie in (0, 10000] Hz", self.rate_hz);
        }
        if let Some(p) = self.rt_priority {
            if !(1..=99).contains(&p) {
                bail!("rt_priority {p}: SCHED_FIFO priorities are 1..=99 (omit it for normal scheduling)");
            }
        }
        if !(self.settle_tol > 0.0 && self.settle_tol.is_finite()) {
            bail!(
                "settle_tol_rad {}: must be a finite number > 0 (radians)",
                self.settle_tol
            );
        }
        if !(self.dwell_s >= 0.0 && self.dwell_s.is_finite()) {
            bail!(
                "dwell_s {}: must be a finite number >= 0 (seconds)",
                self.dwell_s
            );
        }
        if !(self.connect_timeout_s > 0.0 && self.connect_timeout_s <= 86_400.0) {
            bail!(
                "connect_timeout_s {}: must lie in (0, 86400] seconds",
                self.connect_timeout_s
            );
        }
        if !(1..=100_000).contains(&self.log_fsync_every) {
            bail!(
                "log_fsync_every {}: must lie in 1..=100000 records",
                self.log_fsync_every
            );
        }
        if self.log_fsync_ms > 10_000 {
            bail!(
                "log_fsync_ms {}: must lie in 0..=10000 milliseconds",
                self.log_fsync_ms
            );
        }
        if !self.lockstep && self.loop_spin_us as f64 >= 0.5e6 / self.rate_hz {
            bail!(
                "loop_spin_us {}: must be less than half the loop period ({:.0} µs at {} Hz)",
                self.loop_spin_us,
                1e6 / self.rate_hz,
                self.rate_hz
            );
        }
        if self.max_epochs == Some(0) {
            bail!("max_epochs 0: omit it to run until stopped");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<FileConfig> {
        Ok(toml::from_str(text)?)
    }

    #[test]
    fn defaults_file_and_command_line_in_that_order() {
        let file = parse(
            "scenario = \"/s.toml\"\nprefix = \"lab\"\nrate_hz = 50.0\nmode = \"realtime\"\n",
        )
        .unwrap();
        let cli = CliSettings {
            rate_hz: Some(200.0),
            ..Default::default()
        };
        let s = Settings::resolve(cli, file, Some("/var/lib/babble".into())).unwrap();
        assert_eq!(s.scenario, PathBuf::from("/s.toml"));
        assert_eq!(s.prefix, "lab");
        assert_eq!(s.rate_hz, 200.0);
        assert_eq!(s.state_dir, PathBuf::from("/var/lib/babble"));
        assert!(!s.lockstep);
        assert_eq!(s.settle_tol, DEFAULT_SETTLE_TOL_RAD);
        assert_eq!(s.connect_timeout_s, DEFAULT_CONNECT_TIMEOUT_S);
        assert_eq!(s.max_epochs, None);
    }

    #[test]
    fn bad_values_and_unknown_keys_are_errors() {
        assert!(parse("rate_hz = 100.0\nrtpriority = 5\n").is_err());
        assert!(parse("mode = \"fast\"\n").is_err());
        let with = |extra: &str| {
            let f = parse(&format!("scenario = \"/s\"\nstate_dir = \"/t\"\n{extra}")).unwrap();
            Settings::resolve(CliSettings::default(), f, None)
        };
        assert!(with("").is_ok());
        for bad in [
            "rate_hz = 0.0",
            "rate_hz = 20000.0",
            "rate_hz = nan",
            "rt_priority = 0",
            "rt_priority = 100",
            "settle_tol_rad = 0.0",
            "dwell_s = -1.0",
            "connect_timeout_s = inf",
            "max_epochs = 0",
            "log_fsync_every = 0",
            "log_fsync_ms = 20000",
            "loop_spin_us = 5000",
            "prefix = \"\"",
            "prefix = \"a/b\"",
        ] {
            let e = with(bad).unwrap_err().to_string();
            let key = bad.split(' ').next().unwrap();
            assert!(e.contains(key), "{bad}: {e}");
        }
        // lockstep ignores the rate
        assert!(with("mode = \"lockstep\"\nrate_hz = 0.0").is_ok());
    }

    #[test]
    fn missing_scenario_or_state_dir_says_how_to_give_one() {
        let e = Settings::resolve(CliSettings::default(), FileConfig::default(), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("--scenario"), "{e}");
        let f = parse("scenario = \"/s\"").unwrap();
        let e = Settings::resolve(CliSettings::default(), f, None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("StateDirectory"), "{e}");
    }

    #[test]
    fn relative_paths_are_relative_to_the_file() {
        let dir = std::env::temp_dir().join(format!("babble-cfg-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("babbled.toml");
        std::fs::write(
            &p,
            "scenario = \"scenarios/a.toml\"\nstate_dir = \"/abs\"\n",
        )
        .unwrap();
        let f = FileConfig::load(&p).unwrap();
        assert_eq!(f.scenario.unwrap(), dir.join("scenarios/a.toml"));
        assert_eq!(f.state_dir.unwrap(), PathBuf::from("/abs"));
        std::fs::write(&p, "scenario = 3\n").unwrap();
        let e = format!("{:#}", FileConfig::load(&p).unwrap_err());
        assert!(e.contains("babbled.toml"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
