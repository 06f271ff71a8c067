//! File formats read and written: WAV recordings of frames, NMEA 0183 tracks, gpsd's
//! JSON reports, AIS sentences of ships of opportunity; `lines`, the bounded line
//! splitter the live readers share.

pub mod ais;
pub mod gpsd;
pub mod lines;
pub mod nmea;
pub mod wav;
