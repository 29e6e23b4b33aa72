//! What both loop modes share: the learning session, requests from the query
//! thread, status publishing, model snapshots and checkpoints. Owned by one
//! thread (the lockstep loop, or the learner thread in real-time mode).

use crate::checkpoint::Store;
use crate::journal::Record;
use crate::loopstats::LoopStats;
use crate::queries::{demo_verdict, Model, SharedModel, ToLoop};
use crate::safety;
use crate::session::{DemoTry, Event, Session};
use anyhow::{anyhow, Result};
use babble::demos::strategy::{DemoVerdict as Verdict, Mode};
use babble::support::brief;
use babble_protocol::reason::Num;
use babble_protocol::services::{self, STATUS};
use babble_protocol::{
    run_mode, verdict, DemoVerdict, Status, Text, MAX_DIM, MAX_JOINTS, PROTOCOL_VERSION,
};
use crossbeam::channel::{Receiver, Sender};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

mod control;
mod fault;
mod settle;

pub use fault::LearnerFault;

/// Period of automatic snapshots (each sample is in the log anyway; a
/// snapshot bounds the replay at start-up); also on `save` and at a clean
/// stop.
const CHECKPOINT_EVERY: Duration = Duration::from_secs(5);
const STATUS_EVERY: Duration = Duration::from_millis(250);
const SNAPSHOT_EVERY: Duration = Duration::from_millis(5);

pub struct Daemon {
    pub sess: Session,
    /// Snapshots and the sample log (write-ahead: every record is logged
    /// before the session applies it).
    store: Store,
    pub max_epochs: Option<u64>,
    /// Stop cleanly once the arm has made this many movements (all kinds).
    pub max_movements: Option<u64>,
    pub paused: bool,
    pub reason: String,
    pub last_demo: String,
    /// The latest strategy transition (also logged).
    pub strategy_event: String,
    pub q_now: Vec<f64>,
    pub x_now: Vec<f64>,
    pub rate_hz: f64,
    pub stats: Arc<LoopStats>,
    /// Set when the safety layer refused the learner's command: the daemon
    /// holds (sends nothing) until `resume`.
    pub safety_fault: Option<String>,
    /// The refused command, retried on `resume` (the learner has issued it
    /// and waits for its observation; asking for another would break the
    /// replay of the log).
    unsent: Option<(Vec<f64>, u32)>,
    /// Unsettled tries of the command under way, in a row.
    unsettled_tries: u32,
    /// Testing only: corrupts the learner's output before the safety layer.
    pub fault_injection: Option<LearnerFault>,
    /// Testing only (`--fault-hang-after-s`): from then on the learner
    /// thread blocks for good, deaf to the stop flag, as a thread stuck in
    /// a library call would.
    pub hang_at: Option<Instant>,
    refused_demos: u64,
    joint_limits: Vec<[f64; 2]>,
    /// The start posture of a plain learner's one branch (rad).
    home: Vec<f64>,
    query: babble::oarbf::QueryParams,
    model: SharedModel,
    /// The snapshot replaced last, kept one period more, so that the query
    /// thread (which may still hold it) never frees one.
    retired: Option<Arc<Model>>,
    from_queries: Receiver<ToLoop>,
    verdicts: Sender<(u64, DemoVerdict)>,
    node: Node<ipc::Service>,
    status_pub: Publisher<ipc::Service, Status, ()>,
    status_ev: Notifier<ipc::Service>,
    last_status: Instant,
    last_snapshot: Instant,
    last_checkpoint: Instant,
}

pub struct Wiring {
    pub prefix: String,
    pub max_epochs: Option<u64>,
    pub max_movements: Option<u64>,
    pub joint_limits: Vec<[f64; 2]>,
    pub home: Vec<f64>,
    pub query: babble::oarbf::QueryParams,
    pub model: SharedModel,
    pub from_queries: Receiver<ToLoop>,
    pub verdicts: Sender<(u64, DemoVerdict)>,
    pub stats: Arc<LoopStats>,
    pub rate_hz: f64,
}

impl Daemon {
    pub fn new(
        sess: Session,
        store: Store,
        w: Wiring,
        q_now: Vec<f64>,
        x_now: Vec<f64>,
    ) -> Result<Self> {
        let node = services::node::<ipc::Service>("babbled-status").map_err(|e| anyhow!(e))?;
        let status_pub =
            services::pubsub::<_, Status>(&node, &w.prefix, STATUS, services::STATUS_BUFFER)
                .map_err(|e| anyhow!(e))?
                .publisher_builder()
                .create()
                .map_err(|e| anyhow!("status publisher: {e:?}"))?;
        let status_ev = services::event(&node, &w.prefix, STATUS)
            .map_err(|e| anyhow!(e))?
            .notifier_builder()
            .create()
            .map_err(|e| anyhow!("status notifier: {e:?}"))?;
        let now = Instant::now();
        Ok(Daemon {
            sess,
            store,
            max_epochs: w.max_epochs,
            max_movements: w.max_movements,
            paused: false,
            reason: String::new(),
            last_demo: String::new(),
            strategy_event: String::new(),
            q_now,
            x_now,
            rate_hz: w.rate_hz,
            hang_at: None,
            stats: w.stats,
            safety_fault: None,
            unsent: None,
            unsettled_tries: 0,
            fault_injection: None,
            refused_demos: 0,
            joint_limits: w.joint_limits,
            home: w.home,
            query: w.query,
            model: w.model,
            retired: None,
            from_queries: w.from_queries,
            verdicts: w.verdicts,
            node,
            status_pub,
            status_ev,
            last_status: now - STATUS_EVERY,
            last_snapshot: now,
            last_checkpoint: now,
        })
    }

    pub fn mode(&self) -> u32 {
        if self.paused {
            run_mode::PAUSED
        } else if self.safety_fault.is_some()
            || !self.stats.robot_connected.load(Ordering::Relaxed)
            || self.stats.robot_estop.load(Ordering::Relaxed)
        {
            run_mode::HOLD
        } else if matches!(self.sess.gb().strategy().mode(), Mode::Extrinsic(_)) {
            run_mode::EXTRINSIC
        } else {
            run_mode::INTRINSIC
        }
    }

    pub fn status(&self, mode: u32) -> Status {
        let st = &self.stats;
        let mut s = Status {
            version: PROTOCOL_VERSION,
            mode,
            epoch: self.sess.learner.epoch(),
            samples: self.sess.learner.samples(),
            val_rmse_m: self.sess.val_rmse_m,
            test_rmse_m: self.sess.test_rmse_m,
            prototypes: self.sess.gb().llm().len() as u32,
            units: self.sess.learner.units() as u32,
            branch: self.sess.learner.branch() as u32,
            robot_connected: st.robot_connected.load(Ordering::Relaxed) as u32,
            joints: self.q_now.len().min(MAX_JOINTS) as u32,
            dim: self.x_now.len().min(MAX_DIM) as u32,
            q: [0.0; MAX_JOINTS],
            x: [0.0; MAX_DIM],
            rate_hz: self.rate_hz,
            period_p50_us: st.period.quantile(0.5) as f64 / 1e3,
            period_p99_us: st.period.quantile(0.99) as f64 / 1e3,
            lateness_p99_us: if st.lateness.count() > 0 {
                st.lateness.quantile(0.99) as f64 / 1e3
            } else {
                f64::NAN
            },
            overruns: st.overruns(),
            ticks: st.ticks(),
            reason: Text::new(self.safety_fault.as_deref().unwrap_or(&self.reason)),
            last_demo: Text::new(&self.last_demo),
            strategy_event: Text::new(&self.strategy_event),
            branches: self.sess.learner.branches() as u32,
            unreached: self.sess.unreached,
            reach: Text::new(&self.sess.reach),
            movements: self.sess.ledger.counts,
            robot_time_s: self.sess.ledger.robot_time_s,
            test_epoch: self.sess.test_epoch,
        };
        s.q[..s.joints as usize].copy_from_slice(&self.q_now[..s.joints as usize]);
        s.x[..s.dim as usize].copy_from_slice(&self.x_now[..s.dim as usize]);
        s
    }

    pub fn publish_status(&mut self, mode: u32) -> Status {
        let s = self.status(mode);
        if let Ok(mut last) = self.stats.last_status.try_lock() {
            *last = Some(s);
        }
        let _ = self.status_pub.send_copy(s);
        let _ = self.status_ev.notify();
        self.last_status = Instant::now();
        s
    }

    /// Periodic work: status at ≥ 2 Hz, model snapshot for the queries,
    /// the sample log's time-bound fsync. A log that cannot be written
    /// stops the daemon.
    pub fn tick(&mut self) -> Result<()> {
        self.store.sync_if_due()?;
        if self.last_status.elapsed() >= STATUS_EVERY {
            self.publish_status(self.mode());
        }
        if self.last_snapshot.elapsed() >= SNAPSHOT_EVERY {
            let next = Arc::new(Model::of(
                &self.sess.learner,
                Some(&self.model.load()),
                self.query,
                &self.joint_limits,
                &self.q_now,
                &self.x_now,
            ));
            self.retired = Some(self.model.swap(next));
            self.last_snapshot = Instant::now();
        }
        Ok(())
    }

    /// Requests from the query thread; call at safe points only. An error
    /// means the sample log cannot be written: the daemon must stop.
    pub fn handle_requests(&mut self) -> Result<()> {
        while let Ok(msg) = self.from_queries.try_recv() {
            match msg {
                ToLoop::Demo { id, goal } => {
                    if let Err(e) = self.sess.fixed_goals() {
                        let msg =
                            demo_verdict(verdict::REJECTED, f64::NAN, 0.0, 0.0, &e.to_string());
                        let _ = self.verdicts.send((id, msg));
                        continue;
                    }
                    // A demo may add a goal: keep G within its cap, counting
                    // the demonstrations already waiting for their try.
                    if self.sess.gb().goals().len() + self.sess.pending_demos()
                        >= babble::goal_babbling::learner::MAX_GOALS
                    {
                        let _ = self.verdicts.send((
                            id,
                            demo_verdict(
                                verdict::REJECTED,
                                f64::NAN,
                                0.0,
                                0.0,
                                &format!(
                                    "the goal set is full ({} goals); remove goals (babblectl goals remove) before demonstrating more",
                                    babble::goal_babbling::learner::MAX_GOALS
                                ),
                            ),
                        ));
                        continue;
                    }
                    self.store.log(&Record::Demo {
                        id,
                        goal: goal.clone(),
                    })?;
                    self.sess.demo(DemoTry { id, goal })
                }
                ToLoop::DemoRefused { reason } => {
                    // Rate-limited: a faulty perception stack must not
                    // flood the journal.
                    self.refused_demos += 1;
                    let n = self.refused_demos;
                    if n <= 10 || n.is_power_of_two() {
                        tracing::warn!(refused_total = n, "{reason}");
                    }
                    self.last_demo = reason;
                }
                ToLoop::Control(c, reply) => {
                    let a = self.control(c)?;
                    let _ = reply.send(a);
                }
            }
        }
        Ok(())
    }

    /// Removes the IPC resources (shared memory, node files) that dead
    /// processes left behind, e.g. a robot side killed with SIGKILL;
    /// called when the robot goes silent. (iceoryx2 does the same for every
    /// new node at start-up.)
    pub fn cleanup_dead_peers(&self) {
        let Some(s) = babble_protocol::repair::cleanup_dead_nodes(&self.node) else {
            tracing::info!("dead-node cleanup skipped: an unfinished IPC object is under 1 s old (a peer may be creating a service); it runs again when the robot next goes silent");
            return;
        };
        if s.cleanups > 0 || s.failed_cleanups > 0 {
            tracing::info!(
                cleaned = s.cleanups,
                failed = s.failed_cleanups,
                "removed the IPC resources of {} dead process node(s)",
                s.cleanups
            );
        }
    }

    /// The next command for the robot, through the safety layer: the
    /// learner's command clamped into the joint limits, or `None` (hold,
    /// with the reason in status) if it is not finite.
    pub fn next_safe_command(&mut self) -> Option<(Vec<f64>, u32)> {
        if self.safety_fault.is_some() {
            return None;
        }
        let (mut q, m) = match self.unsent.take() {
            Some(c) => c,
            None => {
                let (q, m) = self.sess.next_command();
                let mut q = q.to_vec();
                if let Some(f) = self.fault_injection {
                    f.apply(&mut q, self.sess.learner.samples(), &self.joint_limits);
                }
                (q, m)
            }
        };
        let raw = q.clone();
        match safety::clamp_to_limits(&mut q, &self.joint_limits) {
            Ok(0) => Some((q, m)),
            Ok(n) => {
                let total = self
                    .stats
                    .safety_clamped
                    .fetch_add(n as u64, Ordering::Relaxed)
                    + n as u64;
                if total <= 10 || total.is_power_of_two() {
                    tracing::warn!(
                        clamped_total = total,
                        "safety: the learner's command {raw:?} lies beyond the joint limits; clamped"
                    );
                }
                Some((q, m))
            }
            Err(e) => {
                let why = format!("safety: {e}");
                tracing::error!("{why}");
                self.safety_fault = Some(why);
                self.unsent = Some((raw, m));
                self.publish_status(self.mode());
                None
            }
        }
    }

    /// A new snapshot generation if the session is at a point where the
    /// learner is its whole state; otherwise the log alone (synced) keeps
    /// everything. Returns whether a snapshot was written.
    pub fn checkpoint(&mut self) -> Result<bool> {
        self.last_checkpoint = Instant::now();
        if self.sess.can_snapshot() {
            self.store.snapshot(&self.sess.learner)?;
            // The snapshot holds the learner; the movements so far open
            // its log.
            self.store.log(&Record::Movements {
                counts: self.sess.ledger.counts.to_vec(),
                robot_time_s: self.sess.ledger.robot_time_s,
                at: self.sess.clock_at().to_vec(),
            })?;
            Ok(true)
        } else {
            self.store.sync()?;
            Ok(false)
        }
    }

    /// Feeds one observation to the learner; returns true when the daemon
    /// should stop (--max-epochs or --max-movements reached).
    pub fn observe(&mut self, x: &[f64]) -> Result<bool> {
        self.stats.observations.fetch_add(1, Ordering::Relaxed);
        self.unsettled_tries = 0;
        self.store.log(&Record::Observe {
            q: self.sess.last_command().to_vec(),
            x: x.to_vec(),
        })?;
        let event = self
            .sess
            .observe(x)
            .map_err(|e| anyhow!("learner refused an observation: {e}"))?;
        let moved = self.sess.ledger.total();
        if self.max_movements.is_some_and(|m| moved >= m) {
            tracing::info!(
                "reached --max-movements {moved} (robot time {:.0} s); stopping",
                self.sess.ledger.robot_time_s
            );
            self.publish_status(self.mode());
            return Ok(true);
        }
        match event {
            None => {
                if self.sess.has_branch_events() {
                    self.log_strategy_events();
                    self.publish_status(self.mode());
                }
                Ok(false)
            }
            Some(Event::Epoch {
                epoch,
                samples,
                val_rmse_m,
                test_rmse_m,
            }) => {
                self.log_strategy_events();
                let test = if test_rmse_m.is_finite() {
                    format!(", test RMSE {:.2} mm", test_rmse_m * 1e3)
                } else {
                    String::new()
                };
                tracing::info!(
                    epoch,
                    samples,
                    movements = self.sess.ledger.total(),
                    robot_time_s = self.sess.ledger.robot_time_s,
                    prototypes = self.sess.gb().llm().len(),
                    "epoch {epoch}: validation RMSE {:.2} mm{test}",
                    val_rmse_m * 1e3,
                );
                self.publish_status(self.mode());
                if self.last_checkpoint.elapsed() >= CHECKPOINT_EVERY {
                    // A failed snapshot loses nothing (the log has it all);
                    // a log that cannot be written stops the daemon.
                    if let Err(e) = self.checkpoint() {
                        tracing::error!(
                            "snapshot failed (the sample log still holds everything): {e:#}"
                        );
                        self.store.sync()?;
                    }
                }
                if self.max_epochs.is_some_and(|m| epoch >= m) {
                    tracing::info!("reached --max-epochs {epoch}; stopping");
                    return Ok(true);
                }
                Ok(false)
            }
            Some(Event::Demo {
                id,
                goal,
                verdict: v,
            }) => {
                let msg = match &v {
                    Verdict::Known { error_m, .. } => {
                        self.last_demo =
                            format!("{}: known ({})", brief::pos(&goal), brief::mm(*error_m));
                        demo_verdict(
                            verdict::KNOWN,
                            *error_m,
                            0.0,
                            0.0,
                            "reached already: exploiting, nothing to learn",
                        )
                    }
                    Verdict::Novel {
                        error_m,
                        nd,
                        nnd,
                        goal: index,
                        ..
                    } => {
                        self.last_demo = format!(
                            "{}: novel ({}, ND {}, NND {})",
                            brief::pos(&goal),
                            brief::mm(*error_m),
                            Num(*nd),
                            Num(*nnd)
                        );
                        demo_verdict(
                            verdict::NOVEL,
                            *error_m,
                            *nd,
                            *nnd,
                            &format!(
                                "novel: goal {index}; strategy {}",
                                self.sess.gb().strategy().mode().name()
                            ),
                        )
                    }
                    Verdict::NoStatistics => {
                        self.last_demo = format!("{}: no statistics yet", brief::pos(&goal));
                        demo_verdict(verdict::REJECTED, f64::NAN, 0.0, 0.0, "no error statistics yet (first epoch not finished); demonstrate again shortly")
                    }
                };
                tracing::info!("demonstrated goal {}", self.last_demo);
                self.log_strategy_events();
                // A watcher sees the verdict and any strategy transition
                // at once, not at the next epoch end or tick.
                self.publish_status(self.mode());
                let _ = self.verdicts.send((id, msg));
                Ok(false)
            }
        }
    }

    /// Logs the learner's strategy transitions and branch changes; the
    /// latest goes to status.
    fn log_strategy_events(&mut self) {
        for ev in self.sess.gb_mut().take_events() {
            tracing::info!("strategy: {ev}");
            self.strategy_event = ev.brief();
        }
        for (full, brief) in self.sess.take_branch_events() {
            tracing::info!("branch: {full}");
            self.strategy_event = brief;
        }
    }

    /// Final status and checkpoint on a clean stop.
    /// The `--fault-hang-after-s` injection: never returns once due.
    pub fn maybe_hang(&self) {
        if self.hang_at.is_some_and(|t| Instant::now() >= t) {
            tracing::warn!("fault injection: the learner thread hangs now, deaf to signals (--fault-hang-after-s)");
            loop {
                std::thread::sleep(Duration::from_secs(1));
            }
        }
    }

    /// Whether the learner should be taking observations now (for the
    /// stall report): learning, not paused, not holding.
    pub fn expects_progress(&self) -> bool {
        !self.paused
            && self.safety_fault.is_none()
            && self.stats.robot_connected.load(Ordering::Relaxed)
            && !self.stats.robot_estop.load(Ordering::Relaxed)
    }

    pub fn finish(&mut self) -> Result<Status> {
        let s = self.publish_status(run_mode::STOPPED);
        self.checkpoint()?;
        Ok(s)
    }
}
