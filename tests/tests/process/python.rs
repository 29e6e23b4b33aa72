//! The Python package (`python/`), as a researcher gets it: a fresh virtual
//! environment, `pip install ./python` (with its examples' and tests'
//! extras), then its pytest suite against the real babbled, babble-sim and
//! babblectl binaries of this workspace. pip needs PyPI (iceoryx2, numpy,
//! matplotlib, pytest). `BABBLE_PYTHON` names the interpreter (default
//! `python3`, which must have `venv`).

use babble_tests::{bin, node_entries_of, shm_objects_of, workspace, TempDir};
use std::process::Command;

fn run(cmd: &mut Command, what: &str) -> String {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot start: {e}"));
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.status.success(),
        "{what} failed ({}):\n{text}",
        out.status
    );
    text
}

#[test]
fn pip_install_in_a_fresh_venv_then_pytest_against_real_daemons() {
    if !babble_tests::PYTHON_VENV.met(
        "pip_install_in_a_fresh_venv_then_pytest_against_real_daemons",
        babble_tests::python_has_venv(),
    ) {
        return;
    }
    let dir = TempDir::new("python");
    let bins = bin("babbled", "babbled").parent().unwrap().to_path_buf();
    bin("babble-sim", "babble-sim");
    bin("babblectl", "babblectl");
    let python = std::env::var("BABBLE_PYTHON").unwrap_or_else(|_| "python3".into());
    let venv = dir.path().join("venv");
    run(
        Command::new(&python).args(["-m", "venv"]).arg(&venv),
        &format!("`{python} -m venv` (Debian: apt install python3-venv)"),
    );
    let py = venv.join("bin/python");
    // A copy of the package: pip's build writes build/ and *.egg-info
    // beside the sources, which must not land in the checkout.
    let src = dir.path().join("python");
    run(
        Command::new("cp")
            .arg("-r")
            .arg(workspace().join("python"))
            .arg(&src),
        "copying python/",
    );
    run(
        Command::new(&py)
            .args(["-m", "pip", "install", "-q", "--disable-pip-version-check"])
            .arg(format!("{}[examples,test]", src.display())),
        "pip install ./python",
    );
    let killed = dir.path().join("killed-pids");
    let out = run(
        Command::new(&py)
            .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
            .arg(workspace().join("python/tests"))
            .env("BABBLE_BIN_DIR", &bins)
            .env("BABBLE_KILLED_PIDS", &killed)
            .env("MPLBACKEND", "Agg")
            .env("PYTHONDONTWRITEBYTECODE", "1")
            .current_dir(workspace()),
        "pytest python/tests",
    );
    eprintln!("{out}");
    assert!(out.contains(" passed"), "{out}");
    assert!(!out.contains("skipped"), "no Python test may skip:\n{out}");
    // No IPC file of a SIGKILLed client may be left.
    let pids: Vec<u32> = std::fs::read_to_string(&killed)
        .expect("the kill test records the clients it killed")
        .lines()
        .map(|l| l.trim().parse().unwrap())
        .collect();
    assert!(pids.len() >= 5, "{pids:?}");
    let nodes = node_entries_of(&pids);
    let shm = shm_objects_of(&pids);
    assert!(
        nodes.is_empty() && shm.is_empty(),
        "killed Python clients left IPC files: {nodes:?} {shm:?}"
    );
}
