//! babbled's settings: command-line flags over a TOML configuration file
//! (`--config`, e.g. `/etc/babble/babbled.toml`) over built-in defaults.
//! `deploy/etc/babble/babbled.toml` documents every key with its unit and
//! default. One function, [`Settings::resolve`], checks every value.

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

pub const DEFAULT_PREFIX: &str = "babble";
pub const DEFAULT_RATE_HZ: f64 = 100.0;
pub const DEFAULT_SETTLE_TOL_RAD: f64 = 2e-3;
pub const DEFAULT_DWELL_S: f64 = babble_robots::motion::DEFAULT_SETTLE_S;
pub const DEFAULT_SETTLE_TIMEOUT_S: f64 = 2.0;
pub const DEFAULT_CONNECT_TIMEOUT_S: f64 = 10.0;
/// The sample log's fsync bounds: a power cut loses at most 50 ms or 1000
/// records (a robot's sample takes longer than 50 ms, so there every
/// record is fsynced as it is written; a lockstep run syncs in groups).
pub const DEFAULT_LOG_FSYNC_EVERY: u32 = 1000;
pub const DEFAULT_LOG_FSYNC_MS: u64 = 50;

/// How the daemon drives the robot.
#[derive(Deserialize, Serialize, Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Fixed-rate control loop (`rate_hz`): what runs beside a robot.
    Realtime,
    /// One command, one state, as fast as the robot answers (sim only).
    Lockstep,
}

/// Every setting, declared once for both places it can be given: as a
/// command-line flag (`--rate-hz 200`) and as a key of the configuration
/// file (`rate_hz = 200.0`). Every one is optional; what is given on the
/// command line wins over the file, and the file over the defaults of
/// [`Settings`]. Unknown file keys are errors (a misspelt key must not be
/// silently ignored).
#[derive(clap::Args, Deserialize, Serialize, Debug, Default, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Options {
    /// Scenario file (robot limits, goals, learning parameters).
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scenario: Option<PathBuf>,
    /// Service-name prefix (one babble instance per prefix) [default: babble].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub prefix: Option<String>,
    /// Directory for checkpoints (created if missing) [default under systemd: $STATE_DIRECTORY].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub state_dir: Option<PathBuf>,
    /// Lockstep: one command, one state, as fast as the robot answers
    /// (file: `mode = "lockstep"` or `"realtime"`).
    #[arg(
        long = "lockstep",
        value_enum,
        num_args = 0,
        default_missing_value = "lockstep"
    )]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mode: Option<Mode>,
    /// Control-loop rate in real-time mode (Hz) [default: 100].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rate_hz: Option<f64>,
    /// Real-time mode: run the control loop with SCHED_FIFO at this priority (1-99).
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rt_priority: Option<i32>,
    /// Real-time mode: wake this many µs before each loop deadline and poll
    /// the clock for the rest (costs that much CPU per period; for machines
    /// whose wake-up from idle is slow) [default: 0].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub loop_spin_us: Option<u64>,
    /// Real-time mode: lock all memory (mlockall).
    #[arg(long, num_args = 0, default_missing_value = "true")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mlockall: Option<bool>,
    /// Real-time mode: settled when every joint is within this of the
    /// target (rad) [default: 0.002] (file: `settle_tol_rad`).
    #[arg(long = "settle-tol")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub settle_tol_rad: Option<f64>,
    /// Real-time mode: ...for this long (s) [default: 0.05].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dwell_s: Option<f64>,
    /// Real-time mode: a movement not settled this long (s) after its
    /// trajectory ended is not learned from; the same command is tried
    /// again (three times, then babbled holds) [default: 2].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub settle_timeout_s: Option<f64>,
    /// Seconds to wait for the robot before giving up [default: 10].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub connect_timeout_s: Option<f64>,
    /// Stop cleanly after this many epochs.
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_epochs: Option<u64>,
    /// Stop cleanly once the arm has made this many movements since the
    /// state directory was made (every kind: training, checks,
    /// validations, tests, homes, demos).
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_movements: Option<u64>,
    /// Start `babble-sim serve` on the same scenario and prefix as a child
    /// (file: `spawn_sim = true`).
    #[arg(long = "sim", num_args = 0, default_missing_value = "true")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spawn_sim: Option<bool>,
    /// On a clean stop, write the final status JSON here.
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub status_out: Option<PathBuf>,
    /// fsync the sample log once this many records are unsynced [default: 1000]...
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub log_fsync_every: Option<u32>,
    /// ...or once the last fsync is this many ms old [default: 50; 0: every record].
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub log_fsync_ms: Option<u64>,
}

impl Options {
    /// The configuration file at `path`; relative paths in it are relative
    /// to its directory.
    pub fn load(path: &Path) -> Result<Options> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading configuration {}", path.display()))?;
        let mut c: Options = toml::from_str(&text).with_context(|| {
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

    /// These options over `lower`: each one given here replaces lower's.
    pub fn over(&self, lower: &Options) -> Options {
        let mut t = table(lower);
        t.extend(table(self));
        toml::Value::Table(t)
            .try_into()
            .expect("options re-read from their own serialization")
    }
}

fn table(o: &Options) -> toml::Table {
    toml::Table::try_from(o).expect("options serialize to a TOML table")
}

fn default_prefix() -> String {
    DEFAULT_PREFIX.into()
}
fn default_rate_hz() -> f64 {
    DEFAULT_RATE_HZ
}
fn default_settle_tol() -> f64 {
    DEFAULT_SETTLE_TOL_RAD
}
fn default_dwell_s() -> f64 {
    DEFAULT_DWELL_S
}
fn default_settle_timeout_s() -> f64 {
    DEFAULT_SETTLE_TIMEOUT_S
}
fn default_connect_timeout_s() -> f64 {
    DEFAULT_CONNECT_TIMEOUT_S
}
fn default_log_fsync_every() -> u32 {
    DEFAULT_LOG_FSYNC_EVERY
}
fn default_log_fsync_ms() -> u64 {
    DEFAULT_LOG_FSYNC_MS
}
fn lockstep_mode<'de, D: serde::Deserializer<'de>>(d: D) -> Result<bool, D::Error> {
    Ok(Mode::deserialize(d)? == Mode::Lockstep)
}

/// Resolved, checked settings: [`Options`] with every default filled in.
#[derive(Deserialize, Debug, Clone)]
pub struct Settings {
    pub scenario: PathBuf,
    #[serde(default = "default_prefix")]
    pub prefix: String,
    pub state_dir: PathBuf,
    #[serde(rename = "mode", default, deserialize_with = "lockstep_mode")]
    pub lockstep: bool,
    #[serde(default = "default_rate_hz")]
    pub rate_hz: f64,
    pub rt_priority: Option<i32>,
    /// The loop wakes this long before each deadline and polls the clock
    /// for the rest (µs; 0: it sleeps to the deadline).
    #[serde(default)]
    pub loop_spin_us: u64,
    #[serde(default)]
    pub mlockall: bool,
    /// Settled when every joint is within this of its target (rad).
    #[serde(rename = "settle_tol_rad", default = "default_settle_tol")]
    pub settle_tol: f64,
    /// ...for this long (s).
    #[serde(default = "default_dwell_s")]
    pub dwell_s: f64,
    /// Not settled this long after the trajectory (s): tried again.
    #[serde(default = "default_settle_timeout_s")]
    pub settle_timeout_s: f64,
    #[serde(default = "default_connect_timeout_s")]
    pub connect_timeout_s: f64,
    pub max_epochs: Option<u64>,
    pub max_movements: Option<u64>,
    #[serde(rename = "spawn_sim", default)]
    pub sim: bool,
    pub status_out: Option<PathBuf>,
    /// fsync the sample log after this many records...
    #[serde(default = "default_log_fsync_every")]
    pub log_fsync_every: u32,
    /// ...or once the last fsync is this old (ms; 0: every record).
    #[serde(default = "default_log_fsync_ms")]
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
        cli: &Options,
        file: &Options,
        state_directory: Option<PathBuf>,
    ) -> Result<Settings> {
        let mut given = cli.over(file);
        if given.scenario.is_none() {
            bail!(
                "no scenario: pass --scenario FILE or set `scenario = \"…\"` in the --config file"
            );
        }
        given.state_dir = given.state_dir.or(state_directory);
        if given.state_dir.is_none() {
            bail!("no state directory: pass --state-dir DIR, set `state_dir` in the --config file, or run under systemd with StateDirectory=");
        }
        let s: Settings = toml::Value::Table(table(&given))
            .try_into()
            .context("settings")?;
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
        let rate_ok = self.rate_hz > 0.0 && self.rate_hz <= 10_000.0;
        if !self.lockstep && !rate_ok {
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
        if !(self.settle_timeout_s > 0.0 && self.settle_timeout_s <= 3_600.0) {
            bail!(
                "settle_timeout_s {}: must lie in (0, 3600] seconds",
                self.settle_timeout_s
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
        if self.max_movements == Some(0) {
            bail!("max_movements 0: omit it to run until stopped");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Options> {
        Ok(toml::from_str(text)?)
    }

    #[test]
    fn defaults_file_and_command_line_in_that_order() {
        let file = parse(
            "scenario = \"/s.toml\"\nprefix = \"lab\"\nrate_hz = 50.0\nmode = \"realtime\"\n",
        )
        .unwrap();
        let cli = Options {
            rate_hz: Some(200.0),
            ..Default::default()
        };
        let s = Settings::resolve(&cli, &file, Some("/var/lib/babble".into())).unwrap();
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
            Settings::resolve(&Options::default(), &f, None)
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
            "settle_timeout_s = 0.0",
            "connect_timeout_s = inf",
            "max_epochs = 0",
            "max_movements = 0",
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
        let e = Settings::resolve(&Options::default(), &Options::default(), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("--scenario"), "{e}");
        let f = parse("scenario = \"/s\"").unwrap();
        let e = Settings::resolve(&Options::default(), &f, None)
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
        let f = Options::load(&p).unwrap();
        assert_eq!(f.scenario.unwrap(), dir.join("scenarios/a.toml"));
        assert_eq!(f.state_dir.unwrap(), PathBuf::from("/abs"));
        std::fs::write(&p, "scenario = 3\n").unwrap();
        let e = format!("{:#}", Options::load(&p).unwrap_err());
        assert!(e.contains("babbled.toml"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
