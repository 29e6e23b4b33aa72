//! The service manager's readiness and watchdog protocol (systemd's
//! `sd_notify(3)`), spoken directly: one datagram per message to the Unix
//! socket named by `$NOTIFY_SOCKET` (a path, or `@name` for the abstract
//! namespace). No libsystemd needed; without `$NOTIFY_SOCKET` (not started
//! by systemd with `Type=notify`) every call is a no-op.
//!
//! Messages babble sends: `READY=1` once its IPC services are up and its
//! state is loaded, `WATCHDOG=1` while its control loop is healthy,
//! `STATUS=…` (shown by `systemctl status`), `STOPPING=1` on shutdown.

use std::io;
use std::os::unix::net::{SocketAddr, UnixDatagram};
use std::time::Duration;

/// A connection to the service manager's notification socket.
#[derive(Debug)]
pub struct Notifier {
    sock: UnixDatagram,
    addr: SocketAddr,
    watchdog: Option<Duration>,
}

impl Notifier {
    /// From the environment: `None` when `$NOTIFY_SOCKET` is unset or empty.
    /// The watchdog interval is `$WATCHDOG_USEC` when `$WATCHDOG_PID` is
    /// unset or names this process (systemd sets both for `WatchdogSec=`).
    pub fn from_env() -> io::Result<Option<Notifier>> {
        let Some(path) = std::env::var_os("NOTIFY_SOCKET").filter(|p| !p.is_empty()) else {
            return Ok(None);
        };
        let watchdog = watchdog_from(
            std::env::var("WATCHDOG_USEC").ok().as_deref(),
            std::env::var("WATCHDOG_PID").ok().as_deref(),
            std::process::id(),
        )?;
        Self::connect(path.as_encoded_bytes(), watchdog).map(Some)
    }

    /// To the socket `name` (`@name` = abstract namespace).
    pub fn connect(name: &[u8], watchdog: Option<Duration>) -> io::Result<Notifier> {
        let addr = match name.strip_prefix(b"@") {
            Some(abstract_name) => {
                use std::os::linux::net::SocketAddrExt;
                SocketAddr::from_abstract_name(abstract_name)?
            }
            None => {
                use std::os::unix::ffi::OsStrExt;
                SocketAddr::from_pathname(std::ffi::OsStr::from_bytes(name))?
            }
        };
        let sock = UnixDatagram::unbound()?;
        sock.set_nonblocking(true)?;
        Ok(Notifier {
            sock,
            addr,
            watchdog,
        })
    }

    /// The interval the service manager expects `WATCHDOG=1` within, if it
    /// watches this process.
    pub fn watchdog(&self) -> Option<Duration> {
        self.watchdog
    }

    /// Sends one message (newline-separated `KEY=VALUE` assignments). Never
    /// blocks: a full socket buffer is an error (`WouldBlock`), not a wait.
    pub fn notify(&self, state: &str) -> io::Result<()> {
        let n = self.sock.send_to_addr(state.as_bytes(), &self.addr)?;
        if n != state.len() {
            return Err(io::Error::other("short write to $NOTIFY_SOCKET"));
        }
        Ok(())
    }
}

/// `WATCHDOG_USEC` / `WATCHDOG_PID` → the watchdog interval for process `pid`.
fn watchdog_from(usec: Option<&str>, pid: Option<&str>, me: u32) -> io::Result<Option<Duration>> {
    let bad = |what: &str, v: &str| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{what}={v:?} is not a positive integer"),
        )
    };
    let Some(usec) = usec else { return Ok(None) };
    let us: u64 = usec.parse().map_err(|_| bad("WATCHDOG_USEC", usec))?;
    if us == 0 {
        return Err(bad("WATCHDOG_USEC", usec));
    }
    if let Some(pid) = pid {
        let p: u32 = pid.parse().map_err(|_| bad("WATCHDOG_PID", pid))?;
        if p != me {
            return Ok(None); // meant for another process (e.g. our parent)
        }
    }
    Ok(Some(Duration::from_micros(us)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn watchdog_interval_from_environment_values() {
        assert_eq!(watchdog_from(None, None, 7).unwrap(), None);
        assert_eq!(
            watchdog_from(Some("2000000"), None, 7).unwrap(),
            Some(Duration::from_secs(2))
        );
        assert_eq!(
            watchdog_from(Some("500"), Some("7"), 7).unwrap(),
            Some(Duration::from_micros(500))
        );
        assert_eq!(watchdog_from(Some("500"), Some("8"), 7).unwrap(), None);
        assert!(watchdog_from(Some("0"), None, 7).is_err());
        assert!(watchdog_from(Some("ten"), None, 7).is_err());
        assert!(watchdog_from(Some("5"), Some("x"), 7).is_err());
    }

    #[test]
    fn messages_arrive_on_path_and_abstract_sockets() {
        let dir = std::env::temp_dir().join(format!("babble-sdn-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("notify.sock");
        let _ = std::fs::remove_file(&path);
        let server = UnixDatagram::bind(&path).unwrap();
        let n = Notifier::connect(path.as_os_str().as_encoded_bytes(), None).unwrap();
        n.notify("READY=1\nSTATUS=up").unwrap();
        let mut buf = [0u8; 64];
        let len = server.recv(&mut buf).unwrap();
        assert_eq!(&buf[..len], b"READY=1\nSTATUS=up");
        std::fs::remove_dir_all(&dir).unwrap();

        use std::os::linux::net::SocketAddrExt;
        let name = format!("babble-sdn-test-{}", std::process::id());
        let server =
            UnixDatagram::bind_addr(&SocketAddr::from_abstract_name(name.as_bytes()).unwrap())
                .unwrap();
        let n = Notifier::connect(format!("@{name}").as_bytes(), None).unwrap();
        n.notify("WATCHDOG=1").unwrap();
        let len = server.recv(&mut buf).unwrap();
        assert_eq!(&buf[..len], b"WATCHDOG=1");
    }

    #[test]
    fn a_missing_socket_is_an_error_not_a_hang() {
        let n = Notifier::connect(b"/nonexistent/babble/notify.sock", None).unwrap();
        assert!(n.notify("READY=1").is_err());
    }
}
