//! babble-sim serve as the robot side, driven by raw commands.

use babble_protocol::services::{self, COMMAND, STATE};
use babble_protocol::{mode, JointCommand, RobotState};
use babble_tests::{bin, unique_prefix, workspace, Proc};
use iceoryx2::prelude::*;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// planar10.toml's joint limit as its file writes it (rad): 1.5708, not
/// π/2 to the bit.
#[allow(clippy::approx_constant)]
const JOINT_LIMIT: f64 = 1.5708;

#[test]
fn lockstep_sim_clamps_refuses_and_answers_every_command() {
    let prefix = unique_prefix("sim");
    let _sim = Proc(
        Command::new(bin("babble-sim", "babble-sim"))
            .args([
                "serve",
                "--scenario",
                "sim/scenarios/planar10.toml",
                "--lockstep",
                "--prefix",
                &prefix,
            ])
            .current_dir(workspace())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let node = services::node::<ipc::Service>("babble-test-sim").unwrap();
    let cmds =
        services::pubsub::<_, JointCommand>(&node, &prefix, COMMAND, services::COMMAND_BUFFER)
            .unwrap()
            .publisher_builder()
            .create()
            .unwrap();
    let states = services::pubsub::<_, RobotState>(&node, &prefix, STATE, services::STATE_BUFFER)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();
    let wake = services::event(&node, &prefix, COMMAND)
        .unwrap()
        .notifier_builder()
        .create()
        .unwrap();
    let _ = states.receive();
    // Send until answered (the sim's subscriber connects on its first receive).
    let ask = |seq: u64, q: &[f64]| -> RobotState {
        let deadline = Instant::now() + Duration::from_secs(20);
        let mut last_send = Instant::now() - Duration::from_secs(1);
        loop {
            if last_send.elapsed() > Duration::from_millis(200) {
                cmds.send_copy(JointCommand::new(seq, mode::SAMPLE, q, 0))
                    .unwrap();
                wake.notify().unwrap();
                last_send = Instant::now();
            }
            while let Some(s) = states.receive().unwrap() {
                if s.seq == seq {
                    return *s;
                }
            }
            assert!(Instant::now() < deadline, "no answer to command {seq}");
            std::thread::sleep(Duration::from_millis(2));
        }
    };
    let mut q = [0.2; 10];
    let s = ask(1, &q);
    assert_eq!(&s.q[..10], &q[..]);
    assert_eq!(s.dim, 2);
    // Beyond a joint limit: clamped to it.
    q[1] = 5.0;
    let s = ask(2, &q);
    assert!((s.q[1] - JOINT_LIMIT).abs() < 1e-12, "{:?}", &s.q[..10]);
    // Non-finite: refused, the posture is held (and the sim keeps answering).
    q[1] = f64::NAN;
    let s = ask(3, &q);
    assert!((s.q[1] - JOINT_LIMIT).abs() < 1e-12 && s.q[..10].iter().all(|v| v.is_finite()));
    // Wrong joint count: refused too.
    let s = ask(4, &[0.0; 3]);
    assert!((s.q[1] - JOINT_LIMIT).abs() < 1e-12);
    let s = ask(5, &[0.0; 10]);
    assert_eq!(&s.q[..10], &[0.0; 10]);
}
