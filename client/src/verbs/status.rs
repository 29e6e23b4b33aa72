//! `status [--watch]`.

use crate::conn::Conn;
use crate::output::{out, print, status_text};
use crate::Failure;
use babble_protocol::{status_json, Status};
use std::time::Duration;

pub fn run(c: &mut Conn, st: &Status, watch: bool, j: bool) -> Result<(), Failure> {
    if !watch {
        print(j, &status_json::to_json(st), &status_text(st));
        return Ok(());
    }
    loop {
        let s = c.next_status(Duration::from_secs(5))?;
        if j {
            out(&format!("{}\n", status_json::to_json(&s)));
        } else {
            out(&format!("\x1b[2J\x1b[H{}\n", status_text(&s)));
        }
    }
}
