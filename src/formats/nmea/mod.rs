//! The ship's track as NMEA 0183 text (INTERFACE.md section 5): read from logs (`read`),
//! written back by the simulator and the recorder (`write`), and as it arrives live
//! (`stream`: sockets, serial ports, gpsd's relay).

pub mod read;
pub mod stream;
pub mod write;
pub use read::{parse_nmea_log, read_nmea_file, NmeaLog, NmeaStats, TrackError};
