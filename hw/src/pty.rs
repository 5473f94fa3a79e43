//! Pseudo-terminals for the emulators: a pty pair whose slave is reachable under a
//! chosen path (a symlink), served on the master. A host opens the path as it would
//! `/dev/ttyUSB0`; [`Pty::unplug`] closes both ends, so the host sees the hang-up an
//! unplugged USB adapter gives.

use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

use serialport::{SerialPort, TTYPort};

/// One emulated serial device.
#[derive(Debug)]
pub struct Pty {
    master: TTYPort,
    /// Kept open so the master never reads a hang-up while no host has the port open.
    _slave: TTYPort,
    slave_path: String,
    link: PathBuf,
}

impl Pty {
    /// Creates a pty pair and points `link` at its slave (replacing a stale symlink
    /// there; anything else at `link` is an error).
    pub fn create(link: impl AsRef<Path>) -> io::Result<Self> {
        let link = link.as_ref().to_owned();
        let (mut master, slave) = TTYPort::pair()?;
        let slave_path = slave
            .name()
            .ok_or_else(|| io::Error::other("pty slave without a name"))?;
        master.set_timeout(Duration::ZERO)?;
        match std::fs::symlink_metadata(&link) {
            Ok(meta) if meta.file_type().is_symlink() => std::fs::remove_file(&link)?,
            Ok(_) => {
                return Err(io::Error::new(
                    io::ErrorKind::AlreadyExists,
                    format!("{}: exists and is not a symlink", link.display()),
                ));
            }
            Err(_) => {}
        }
        std::os::unix::fs::symlink(&slave_path, &link)?;
        Ok(Self {
            master,
            _slave: slave,
            slave_path,
            link,
        })
    }

    /// The link path (what hosts open).
    pub fn link(&self) -> &Path {
        &self.link
    }

    /// The slave's own path (`/dev/pts/N`).
    pub fn slave_path(&self) -> &str {
        &self.slave_path
    }

    /// Reads what the host sent, without waiting: `Ok(0)` when nothing is there.
    pub fn read_host(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        match self.master.read(buf) {
            Ok(n) => Ok(n),
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock
                ) =>
            {
                Ok(0)
            }
            Err(e) => Err(e),
        }
    }

    /// Sends device bytes to the host. When the pty's buffer is full (nobody reads the
    /// port) the rest is dropped, as a UART's bytes are with nobody listening; returns
    /// how many bytes went out.
    pub fn write_device(&mut self, bytes: &[u8]) -> io::Result<usize> {
        let mut sent = 0;
        while sent < bytes.len() {
            match self.master.write(&bytes[sent..]) {
                Ok(0) => break,
                Ok(n) => sent += n,
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock
                    ) =>
                {
                    break;
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        Ok(sent)
    }

    /// Closes the device: the link goes, and a host that has the port open sees a
    /// hang-up.
    pub fn unplug(self) {
        drop(self);
    }
}

impl Drop for Pty {
    fn drop(&mut self) {
        // Remove the link only if it is still ours.
        if std::fs::read_link(&self.link).is_ok_and(|t| t == Path::new(&self.slave_path)) {
            let _ = std::fs::remove_file(&self.link);
        }
    }
}
