//! The daemon's AIS input (`[ais] udp_listen`): UDP datagrams of NMEA sentences from an
//! AIS receiver or relay (AIS-catcher, rtl-ais, gpsd's relay). The socket is read without
//! blocking once per round of the ingest thread (at least every 50 ms, the WaitSet's
//! interval): a datagram waits in the kernel's buffer, never in ours. A sentence is timed
//! by its TAG block or, without one, by its arrival (INTERFACE.md section 5).

use std::net::{SocketAddr, UdpSocket};
use std::time::Instant;

use crate::base::events;
use crate::formats::ais::{AisPosition, AisStatic, AisStats, AisStream};
use crate::pipeline::Throttle;
use crate::traffic::TrafficDriver;

/// The largest datagram taken whole (a UDP payload's limit).
const DATAGRAM_BYTES: usize = 65_536;
/// Datagrams taken in one round at most, so that a flood cannot starve the frames.
const DATAGRAMS_PER_ROUND: usize = 4096;

#[derive(Debug, thiserror::Error)]
#[error("ais.udp_listen = \"{address}\": cannot listen for AIS there: {source}")]
pub struct AisBindError {
    pub address: SocketAddr,
    pub source: std::io::Error,
}

/// What the input received.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct AisInputCounts {
    pub datagrams: u64,
    pub bytes: u64,
    /// Receive errors other than "nothing waiting".
    pub receive_errors: u64,
}

/// See the module documentation.
pub struct AisInput {
    socket: UdpSocket,
    address: SocketAddr,
    stream: AisStream,
    buffer: Vec<u8>,
    positions: Vec<AisPosition>,
    statics: Vec<AisStatic>,
    counts: AisInputCounts,
    warning: Throttle,
}

impl AisInput {
    /// Binds `address` (non-blocking).
    pub fn bind(address: SocketAddr) -> Result<AisInput, AisBindError> {
        let error = |source| AisBindError { address, source };
        let socket = UdpSocket::bind(address).map_err(error)?;
        socket.set_nonblocking(true).map_err(error)?;
        let address = socket.local_addr().unwrap_or(address);
        tracing::info!(
            event = events::AIS_INPUT_LISTENING,
            address = %address,
            "listening for AIS datagrams"
        );
        Ok(AisInput {
            socket,
            address,
            stream: AisStream::default(),
            buffer: vec![0; DATAGRAM_BYTES],
            positions: Vec::with_capacity(64),
            statics: Vec::with_capacity(16),
            counts: AisInputCounts::default(),
            warning: Throttle::default(),
        })
    }

    /// The address bound (with the port the system chose for port 0).
    pub fn address(&self) -> SocketAddr {
        self.address
    }

    pub fn counts(&self) -> &AisInputCounts {
        &self.counts
    }

    /// The sentences' counts (checksums, fragments, garbage, ...).
    pub fn stats(&self) -> &AisStats {
        self.stream.stats()
    }

    /// Takes what is waiting into `driver`; returns the datagrams taken.
    pub fn drain(&mut self, driver: &mut TrafficDriver) -> usize {
        let mut taken = 0;
        while taken < DATAGRAMS_PER_ROUND {
            let n = match self.socket.recv_from(&mut self.buffer) {
                Ok((n, _)) => n,
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => break,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => {
                    self.counts.receive_errors += 1;
                    if let Some(count) = self.warning.hit(Instant::now()) {
                        tracing::error!(
                            event = events::AIS_INPUT_FAILED,
                            error = %e,
                            count,
                            "AIS datagrams cannot be received"
                        );
                    }
                    break;
                }
            };
            taken += 1;
            self.counts.datagrams += 1;
            self.counts.bytes += n as u64;
            let arrival_ns = chrono::Utc::now().timestamp_nanos_opt().unwrap_or(0);
            self.positions.clear();
            self.statics.clear();
            self.stream.push_datagram(
                &self.buffer[..n],
                arrival_ns,
                &mut self.positions,
                &mut self.statics,
            );
            // Statics first: a ship's first position then finds its dimensions.
            for s in &self.statics {
                driver.on_ais_static(s);
            }
            for p in &self.positions {
                driver.on_ais_position(p);
            }
        }
        taken
    }
}
