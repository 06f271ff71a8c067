//! File formats read and written: WAV recordings of frames, NMEA 0183 tracks.

pub mod nmea;
pub mod wav;
