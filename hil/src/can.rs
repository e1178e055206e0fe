//! Small SocketCAN helpers on top of the `socketcan` crate.

use socketcan::{CanFrame, CanSocket, EmbeddedFrame, Frame, Socket, StandardId};
use std::io;
use std::time::Duration;

/// Opens a raw CAN socket on `iface` with a read timeout.
pub fn open(iface: &str, read_timeout: Duration) -> io::Result<CanSocket> {
    let s = CanSocket::open(iface)
        .map_err(|e| io::Error::new(e.kind(), format!("open CAN interface {iface}: {e}")))?;
    s.set_read_timeout(read_timeout)?;
    Ok(s)
}

/// Builds a classic data frame with a standard id; `None` if the id or the length is invalid.
pub fn frame(id: u16, data: &[u8]) -> Option<CanFrame> {
    CanFrame::new(StandardId::new(id)?, data)
}

/// The 11-bit id of a standard data frame, `None` for extended, remote or error frames.
pub fn std_id(f: &CanFrame) -> Option<u16> {
    match f {
        CanFrame::Data(d) if !d.is_extended() => Some(d.raw_id() as u16),
        _ => None,
    }
}

/// Sets an interface administratively up or down (SIOCSIFFLAGS), like `ip link set IFACE up`.
pub fn set_link(iface: &str, up: bool) -> io::Result<()> {
    let name = iface.as_bytes();
    if name.is_empty() || name.len() >= libc::IFNAMSIZ {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "bad interface name",
        ));
    }
    // SAFETY: plain ioctls on a socket we own, with a zero-initialised ifreq whose name is
    // NUL-terminated (checked length above).
    unsafe {
        let fd = libc::socket(libc::AF_INET, libc::SOCK_DGRAM | libc::SOCK_CLOEXEC, 0);
        if fd < 0 {
            return Err(io::Error::last_os_error());
        }
        let mut req: libc::ifreq = std::mem::zeroed();
        for (d, s) in req.ifr_name.iter_mut().zip(name) {
            *d = *s as libc::c_char;
        }
        let mut rc = libc::ioctl(fd, libc::SIOCGIFFLAGS, &mut req);
        if rc == 0 {
            let mut flags = req.ifr_ifru.ifru_flags;
            if up {
                flags |= libc::IFF_UP as libc::c_short;
            } else {
                flags &= !(libc::IFF_UP as libc::c_short);
            }
            req.ifr_ifru.ifru_flags = flags;
            rc = libc::ioctl(fd, libc::SIOCSIFFLAGS, &req);
        }
        let err = io::Error::last_os_error();
        libc::close(fd);
        if rc != 0 {
            return Err(err);
        }
    }
    Ok(())
}
