//! The edges (std only): UDP socket, SocketCAN, monotonic clock and deadlines, real-time
//! set-up. (Filled in by the firmware work, issue 3.)
