//! The names of the telemetry events, in one place: every `tracing` event sonorient
//! logs carries one of these as its `event` field, so operators and tests can match on
//! it. The level is the one it is logged at; an error means data was lost or an operator
//! must act.

/// Frames arrive again after acquisition_silent (info).
pub const ACQUISITION_RESUMED: &str = "acquisition_resumed";
/// The daemon's AIS input failed to bind or receive (error: no AIS comes in).
pub const AIS_INPUT_FAILED: &str = "ais_input_failed";
/// The daemon listens for AIS datagrams on ais.udp_listen (info).
pub const AIS_INPUT_LISTENING: &str = "ais_input_listening";
/// No frame for live.frame_deadline_s: the acquisition stopped or its link is down (warn).
pub const ACQUISITION_SILENT: &str = "acquisition_silent";
/// An update gave no bearing at one frequency: a silent or non-finite covariance (warn).
pub const BEARING_FAILED: &str = "bearing_failed";
/// The recorder opened a new WAV chunk (info).
pub const CHUNK_STARTED: &str = "chunk_started";
/// Iceoryx2 resources of dead processes removed at start (info; warn when some could not be).
pub const DEAD_NODES_CLEANED: &str = "dead_nodes_cleaned";
/// Iceoryx2 resources of dead processes that could not be removed: another user's files,
/// or another process removing them at the same moment (warn, once per change of count).
pub const DEAD_NODES_CLEANUP_FAILED: &str = "dead_nodes_cleanup_failed";
/// The fix gate moved its reference after repeated speed refusals (warn).
pub const FIX_REANCHORED: &str = "fix_reanchored";
/// GPS fixes refused by the fix gate, by reason, throttled with counts (warn).
pub const FIX_REJECTED: &str = "fix_rejected";
/// A recording without fixes.csv: its fixes taken from fixes.nmea (info).
pub const FIXES_FROM_NMEA: &str = "fixes_from_nmea";
/// A frame timestamp jump: the update window and covariance memory restarted (warn).
pub const FRAME_DISCONTINUITY: &str = "frame_discontinuity";
/// Frames refused by the pipeline, by reason, throttled with counts (warn).
pub const FRAME_REJECTED: &str = "frame_rejected";
/// The recorder skipped a frame it cannot store (warn).
pub const FRAME_SKIPPED: &str = "frame_skipped";
/// Sequence gaps while recording: frames lost before they reached the recorder (error).
pub const FRAMES_LOST: &str = "frames_lost";
/// A frequency beyond chi-square(1) 99.9% of the others left out of the combination (info).
pub const FREQUENCY_LEFT_OUT: &str = "frequency_left_out";
/// `sonorient gps-forward` stopped, with its counts (info).
pub const GPS_FORWARD_STOPPED: &str = "gps_forward_stopped";
/// The GPS forwarder waits for the daemon to create the gps service (info, once).
pub const GPS_FORWARD_WAITING: &str = "gps_forward_waiting";
/// The GPS forwarder's input (gpsd, TCP, UDP, serial) is open (info).
pub const GPS_INPUT_CONNECTED: &str = "gps_input_connected";
/// The GPS forwarder's input cannot be opened or broke; it is retried (warn).
pub const GPS_INPUT_LOST: &str = "gps_input_lost";
/// NMEA sentences the GPS forwarder refused, with counts, at most every 10 s (warn).
pub const GPS_INPUT_REJECTED: &str = "gps_input_rejected";
/// A fix far older than the last one the forwarder published: the receiver's clock
/// jumped back, or that fix was dated wrongly; forwarding goes on from it (warn).
pub const GPS_TIME_JUMP: &str = "gps_time_jump";
/// A frequency's refined lag sat on its refinement range's edge: the range moved (debug).
pub const LAG_RANGE_MOVED: &str = "lag_range_moved";
/// The daemon subscribed to its inputs (info).
pub const INGEST_READY: &str = "ingest_ready";
/// Damaged journal lines skipped or a torn tail cut at start, with the bytes and an estimate of the records lost (warn).
pub const JOURNAL_DAMAGED: &str = "journal_damaged";
/// Inputs not newer than the journal's at a restart skipped as the same run fed again
/// (issue 11 item 12), throttled with counts (warn).
pub const INPUT_DUPLICATE: &str = "input_duplicate";
/// Journal records outside the config skipped at a restart (warn).
pub const JOURNAL_RECORDS_REFUSED: &str = "journal_records_refused";
/// The journal renamed for a fresh run (--reset) (info).
pub const JOURNAL_RESET: &str = "journal_reset";
/// The journal could not be synced to disk (warn).
pub const JOURNAL_SYNC_FAILED: &str = "journal_sync_failed";
/// The journal cannot be written: the run would not survive a restart (error).
pub const JOURNAL_WRITE_FAILED: &str = "journal_write_failed";
/// A narrowband line found in the LOFAR spectrum was confirmed and given bearings
/// (`bearing.frequencies_hz = "auto"`; info).
pub const LINE_CONFIRMED: &str = "line_confirmed";
/// A line ended: missed in 3 integration periods, or replaced by a stronger one beyond
/// `bearing.max_lines` (info).
pub const LINE_ENDED: &str = "line_ended";
/// The input services are open (info).
pub const LISTENING: &str = "listening";
/// An output could not be published (warn).
pub const PUBLISH_FAILED: &str = "publish_failed";
/// An iceoryx2 receive failed (warn).
pub const RECEIVE_FAILED: &str = "receive_failed";
/// The recorder started (info).
pub const RECORD_START: &str = "record_start";
/// The recorder stopped, with its counts (info).
pub const RECORD_STOP: &str = "record_stop";
/// The recorder cannot write: data is being lost (error).
pub const RECORD_WRITE_FAILED: &str = "record_write_failed";
/// A recording's `[array]` geometry (position, sensors, spacing, sound speed) differs from
/// the config's: the replay uses the config's, and says each field (warn).
pub const RECORDING_ARRAY_DIFFERS: &str = "recording_array_differs";
/// A recording ends without its last checkpoint (a killed recorder) (warn).
pub const RECORDING_INCOMPLETE: &str = "recording_incomplete";
/// The daemon starts or continues a calibration run (info).
pub const RUN_START: &str = "run_start";
/// The daemon stopped, with its counts (info).
pub const RUN_STOP: &str = "run_stop";
/// Frames lost between two of one publisher (debug; counted in the status).
pub const SEQUENCE_GAP: &str = "sequence_gap";
/// An output service opened without history: late subscribers miss the last value (warn).
pub const SERVICE_WITHOUT_HISTORY: &str = "service_without_history";
/// SIGINT/SIGTERM handlers could not be installed (warn).
pub const SIGNALS_UNAVAILABLE: &str = "signals_unavailable";
/// One refit of the sine fit, with its time (debug).
pub const SINE_REFIT: &str = "sine_refit";
/// Snapshots far from the recent power level left out of an update (warn).
pub const SNAPSHOTS_REJECTED: &str = "snapshots_rejected";
/// The bearing chain set up for a stream sample rate (info).
pub const STREAM_RATE: &str = "stream_rate";
/// A new or restarted frame publisher (info).
pub const STREAM_RESTART: &str = "stream_restart";
/// The recorder saw a frame timestamp jump and started a new chunk (warn).
pub const TIME_JUMP: &str = "time_jump";
/// The traffic passes show a turn of the array (warn: the array moved), once as it shows.
pub const TRAFFIC_CHANGE_DETECTED: &str = "traffic_change_detected";
/// The traffic passes no longer show the turn reported before (info).
pub const TRAFFIC_CHANGE_CLEARED: &str = "traffic_change_cleared";
/// A ship's pass of the traffic estimate ended, its solution journaled (info).
pub const TRAFFIC_PASS_ENDED: &str = "traffic_pass_ended";
/// A turn of the array found inside the ships' fits going on, which are cut there (info).
pub const TRAFFIC_TURN_INSIDE_FITS: &str = "traffic_turn_inside_fits";
/// `sonorient web` lost or could not open the daemon's services, and tries again (warn).
pub const WEB_IPC_FAILED: &str = "web_ipc_failed";
/// `sonorient web` serves the live page on an address (info).
pub const WEB_LISTENING: &str = "web_listening";
/// A page refused: web.max_pages event streams are open already (warn, throttled).
pub const WEB_PAGE_REFUSED: &str = "web_page_refused";
/// `sonorient web` subscribed to the daemon's services (info).
pub const WEB_SUBSCRIBED: &str = "web_subscribed";
/// `sonorient web` waits for the daemon to create its services (info, once per wait).
pub const WEB_WAITING: &str = "web_waiting";
