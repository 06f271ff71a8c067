//! Programs that talk to a running daemon over iceoryx2 from outside: the acquisition and
//! GPS player of `simulate --live` (`player`) and the live readout (`watch`).

pub mod player;
pub mod watch;
