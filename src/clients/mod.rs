//! Programs that talk to a running daemon over iceoryx2 from outside: the acquisition and
//! GPS player of `simulate --live` (`player`), the live readout (`watch`, with the
//! ships of traffic mode in `watch_traffic`) and the GPS
//! forwarder from real receivers (`gps_forward`).

pub mod gps_forward;
pub mod player;
pub mod watch;
mod watch_traffic;
