#!/usr/bin/env python3
"""Example acquisition client for sonorient, written with the iceoryx2 Python bindings.

Plays a recording into a running `sonorient run` daemon the way the array's acquisition
process and the ship's GPS forwarder would: the WAV's samples as frames on
`{root}/frames` and the NMEA log's fixes on `{root}/gps`, in time order, paced at
`--speed` times real time (0 = as fast as possible). Layouts: INTERFACE.md section 6
and deploy/include/sonorient.h.

    python3 publish_recording.py --wav frames.wav --gps track.nmea \\
        --start 2026-06-01T10:00:00Z [--service-root sonorient] [--speed 1] [--frame-samples 1024]

Both services are opened with `open_or_create` asking for nothing beyond the types, so it
works whether the daemon or this client created them; when this client creates them they
get iceoryx2's defaults (a 2-frame subscriber buffer), so start the daemon first.
"""

import argparse
import array
import ctypes
import datetime
import math
import re
import sys
import time

import iceoryx2 as iox2

LAYOUT_VERSION = 1


class SonorientFrameHeader(ctypes.Structure):
    """User header of a frame; the payload is f32[channels * samples_per_channel], channel-major."""

    _fields_ = [
        ("layout_version", ctypes.c_uint32),
        ("channels", ctypes.c_uint32),
        ("samples_per_channel", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("sequence", ctypes.c_uint64),
        ("timestamp_ns", ctypes.c_int64),
        ("sample_rate_hz", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name the Rust and C sides register (not the Python class name)."""
        return "SonorientFrameHeader"


class SonorientGpsFix(ctypes.Structure):
    """A GPS fix on {root}/gps."""

    _fields_ = [
        ("layout_version", ctypes.c_uint32),
        ("quality", ctypes.c_uint32),
        ("timestamp_ns", ctypes.c_int64),
        ("latitude_deg", ctypes.c_double),
        ("longitude_deg", ctypes.c_double),
        ("hdop", ctypes.c_float),
        ("source_id", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name the Rust and C sides register."""
        return "SonorientGpsFix"


# The wire layouts are fixed; a ctypes surprise (packing, platform) must not go out.
assert ctypes.sizeof(SonorientFrameHeader) == 40 and ctypes.alignment(SonorientFrameHeader) == 8
assert ctypes.sizeof(SonorientGpsFix) == 40 and ctypes.alignment(SonorientGpsFix) == 8


class InputError(Exception):
    """A recording, log or argument this client cannot use."""


# --- time -------------------------------------------------------------------------------

RFC3339 = re.compile(
    r"^(\d{4})-(\d{2})-(\d{2})[Tt ](\d{2}):(\d{2}):(\d{2})(?:\.(\d{1,9}))?([Zz]|[+-]\d{2}:\d{2})$"
)
EPOCH = datetime.datetime(1970, 1, 1, tzinfo=datetime.timezone.utc)


def parse_rfc3339_ns(text):
    """UTC ns of an RFC 3339 time, exact to the nanosecond (datetime stops at microseconds)."""
    m = RFC3339.match(text.strip())
    if not m:
        raise InputError(f"`{text}` is not an RFC 3339 time (e.g. 2026-06-01T10:00:00Z)")
    year, month, day, hour, minute, second = (int(g) for g in m.groups()[:6])
    fraction, zone = m.group(7) or "", m.group(8)
    if zone in ("Z", "z"):
        offset = datetime.timedelta(0)
    else:
        sign = -1 if zone[0] == "-" else 1
        offset = sign * datetime.timedelta(hours=int(zone[1:3]), minutes=int(zone[4:6]))
    try:
        t = datetime.datetime(year, month, day, hour, minute, second,
                              tzinfo=datetime.timezone(offset))
    except ValueError as e:
        raise InputError(f"`{text}` is not a valid time: {e}") from None
    whole_s = (t - EPOCH) // datetime.timedelta(seconds=1)
    return whole_s * 1_000_000_000 + int(fraction.ljust(9, "0") or 0)


def round_half_away(x):
    """Rust's f64::round for x >= 0 (Python's round() rounds half to even)."""
    whole = math.floor(x)
    return whole + 1 if x - whole >= 0.5 else whole


def sample_time_ns(start_ns, index, sample_rate_hz):
    """The stamp of sample `index`, computed exactly as sonorient's replay does
    (src/time.rs: start + round(index / fs * 1e9)), so live and replay agree to the ns."""
    return start_ns + round_half_away(index / sample_rate_hz * 1e9)


# --- WAV ----------------------------------------------------------------------------------

WAVE_FORMAT_PCM = 1
WAVE_FORMAT_IEEE_FLOAT = 3
WAVE_FORMAT_EXTENSIBLE = 0xFFFE


class Wav:
    """A PCM16 or float32 WAV (plain or WAVE_FORMAT_EXTENSIBLE), read in blocks of frames."""

    def __init__(self, path):
        self.path = path
        self.file = open(path, "rb")
        head = self.file.read(12)
        if len(head) < 12 or head[0:4] != b"RIFF" or head[8:12] != b"WAVE":
            raise InputError(f"{path} is not a RIFF/WAVE file")
        file_size = self.file.seek(0, 2)
        self.file.seek(12)
        fmt = None
        while True:
            chunk = self.file.read(8)
            if len(chunk) < 8:
                raise InputError(f"{path} has no data chunk")
            chunk_id, size = chunk[0:4], int.from_bytes(chunk[4:8], "little")
            if chunk_id == b"fmt ":
                fmt = self.file.read(size)
                if len(fmt) < 16:
                    raise InputError(f"{path}: fmt chunk of {len(fmt)} bytes")
            elif chunk_id == b"data":
                if fmt is None:
                    raise InputError(f"{path}: data chunk before the fmt chunk")
                self.data_offset = self.file.tell()
                # A recorder killed mid-file leaves a size that overshoots the file.
                size = min(size, file_size - self.data_offset)
                break
            else:
                self.file.seek(size, 1)
            if size % 2:
                self.file.seek(1, 1)  # RIFF chunks are padded to even sizes
        tag = int.from_bytes(fmt[0:2], "little")
        self.channels = int.from_bytes(fmt[2:4], "little")
        self.sample_rate_hz = float(int.from_bytes(fmt[4:8], "little"))
        block_align = int.from_bytes(fmt[12:14], "little")
        bits = int.from_bytes(fmt[14:16], "little")
        if tag == WAVE_FORMAT_EXTENSIBLE:
            if len(fmt) < 40:
                raise InputError(f"{path}: WAVE_FORMAT_EXTENSIBLE fmt chunk too short")
            tag = int.from_bytes(fmt[24:26], "little")  # first two bytes of the sub-format GUID
        if (tag, bits) == (WAVE_FORMAT_IEEE_FLOAT, 32):
            self.typecode, self.scale = "f", None
        elif (tag, bits) == (WAVE_FORMAT_PCM, 16):
            self.typecode, self.scale = "h", 1.0 / 32768.0  # as sonorient's WAV reader
        else:
            raise InputError(f"{path}: format {tag} with {bits} bits; need float32 or PCM16")
        if self.channels == 0 or self.sample_rate_hz <= 0 or block_align != self.channels * bits // 8:
            raise InputError(f"{path}: inconsistent fmt chunk")
        self.block_align = block_align
        self.frames = size // block_align

    def read(self, first, count):
        """Samples first..first+count of every channel, channel-major, as array('f')."""
        self.file.seek(self.data_offset + first * self.block_align)
        raw = array.array(self.typecode)
        raw.frombytes(self.file.read(count * self.block_align))
        if sys.byteorder == "big":
            raw.byteswap()  # WAV is little-endian
        if self.scale is not None:
            raw = array.array("f", (x * self.scale for x in raw))
        out = array.array("f")
        for c in range(self.channels):
            out.extend(raw[c::self.channels])  # de-interleave: channel c's samples in a row
        return out


# --- NMEA ---------------------------------------------------------------------------------

HALF_DAY_NS = 12 * 3600 * 1_000_000_000


def nmea_fields(line, stats):
    """The comma-separated fields of a well-framed sentence, the checksum verified when
    present (as sonorient's replay reads logs); None, counted, otherwise."""
    if not line.startswith(("$", "!")) or not line.isascii():
        stats["unparsable"] += 1
        return None
    body, star, given = line[1:].partition("*")
    if star:
        if len(given) != 2 or any(ch not in "0123456789abcdefABCDEF" for ch in given):
            stats["unparsable"] += 1
            return None
        computed = 0
        for b in body.encode("ascii"):
            computed ^= b
        if computed != int(given, 16):
            stats["bad_checksum"] += 1
            return None
    return body.split(",")


def nmea_time_ns(text):
    """Nanoseconds into the day of hhmmss[.sss]."""
    if len(text) < 6 or not text[:6].isdigit():
        raise ValueError(text)
    hours, minutes = int(text[0:2]), int(text[2:4])
    seconds = float(text[4:])
    if hours >= 24 or minutes >= 60 or not 0 <= seconds < 60:
        raise ValueError(text)
    whole = math.floor(seconds)
    nanos = round_half_away((seconds - whole) * 1e9)
    return ((hours * 60 + minutes) * 60 + whole) * 1_000_000_000 + nanos


def nmea_date_ns(text):
    """UTC ns of midnight of ddmmyy (83..99 are the 1900s, as the nmea crate reads them)."""
    if len(text) != 6 or not text.isdigit():
        raise ValueError(text)
    day, month, yy = int(text[0:2]), int(text[2:4]), int(text[4:6])
    year = 1900 + yy if yy >= 83 else 2000 + yy
    d = datetime.datetime(year, month, day, tzinfo=datetime.timezone.utc)
    return (d - EPOCH) // datetime.timedelta(seconds=1) * 1_000_000_000


def nmea_position(f):
    """(lat, lon) in degrees from ddmm.mmm,N,dddmm.mmm,E; None when all four are empty."""
    if not any(f[:4]):
        return None
    lat_text, ns, lon_text, ew = f[:4]
    if ns not in ("N", "S") or ew not in ("E", "W") or len(lat_text) < 4 or len(lon_text) < 5:
        raise ValueError(f)
    lat = int(lat_text[:2]) + float(lat_text[2:]) / 60.0
    lon = int(lon_text[:3]) + float(lon_text[3:]) / 60.0
    lat, lon = (-lat if ns == "S" else lat), (-lon if ew == "W" else lon)
    if abs(lat) > 90 or abs(lon) > 180:
        raise ValueError(f)
    return lat, lon


def read_nmea(path):
    """The fixes of an RMC/GGA log, RMC and GGA of one epoch merged (GGA rules quality,
    hdop and position; RMC gives the date), in the file's order, and the skip counts."""
    stats = {k: 0 for k in ("rmc", "gga", "bad_checksum", "unparsable", "no_date",
                            "no_position", "ignored")}
    fixes, pending, last_rmc = [], None, None  # last_rmc: (midnight ns, time of day ns)

    def flush():
        if pending is None:
            return
        if pending["position"] is None:
            stats["no_position"] += 1
            return
        lat, lon = pending["position"]
        # Quality 0 goes out too: the daemon rejects and counts it, as a forwarder expects.
        fixes.append((pending["t"], lat, lon, pending["quality"], pending["hdop"]))

    with open(path, "rb") as file:
        text = file.read().decode("ascii", errors="replace")
    for line in text.splitlines():
        line = line.strip()
        if not line:
            continue
        f = nmea_fields(line, stats)
        if f is None:
            continue
        kind = f[0][2:] if len(f[0]) == 5 else ""
        try:
            if kind == "RMC" and len(f) >= 10:
                quality = {"A": 1, "D": 2}.get(f[2], 0)
                position = nmea_position(f[3:7])
                if not f[1] or not f[9]:
                    stats["no_date"] += 1
                    continue
                day, tod = nmea_date_ns(f[9]), nmea_time_ns(f[1])
                last_rmc = (day, tod)
                epoch = dict(t=day + tod, position=position, quality=quality,
                             hdop=math.nan, rmc=True, gga=False)
            elif kind == "GGA" and len(f) >= 9:
                quality = int(f[6]) if f[6] else 0
                position = nmea_position(f[2:6])
                hdop = float(f[8]) if f[8] else math.nan
                if last_rmc is None:
                    stats["no_date"] += 1
                    continue
                tod = nmea_time_ns(f[1])
                t = last_rmc[0] + tod
                rmc_t = last_rmc[0] + last_rmc[1]
                if t - rmc_t < -HALF_DAY_NS:
                    t += 2 * HALF_DAY_NS  # just past midnight after the RMC
                elif t - rmc_t > HALF_DAY_NS:
                    t -= 2 * HALF_DAY_NS
                epoch = dict(t=t, position=position, quality=quality, hdop=hdop,
                             rmc=False, gga=True)
            else:
                stats["ignored"] += 1
                continue
        except ValueError:
            stats["unparsable"] += 1
            continue
        stats["rmc" if epoch["rmc"] else "gga"] += 1
        if (pending is not None and pending["t"] == epoch["t"]
                and ((epoch["gga"] and not pending["gga"]) or (epoch["rmc"] and not pending["rmc"]))):
            if epoch["gga"]:
                pending.update(quality=epoch["quality"], hdop=epoch["hdop"],
                               position=epoch["position"] or pending["position"])
            else:
                pending["position"] = pending["position"] or epoch["position"]
            pending.update(rmc=True, gga=True)
            continue
        flush()
        pending = epoch
    flush()
    return fixes, stats


# --- publishing ---------------------------------------------------------------------------


def open_services(node, root, leaf, payload, user_header=None):
    """The publish-subscribe service and the event service of the same name, both with
    open_or_create and nothing asked beyond the types (INTERFACE.md section 6)."""
    name = iox2.ServiceName.new(f"{root}/{leaf}")
    try:
        builder = node.service_builder(name).publish_subscribe(payload)
        if user_header is not None:
            builder = builder.user_header(user_header)
        pubsub = builder.open_or_create()
        event = node.service_builder(name).event().open_or_create()
        return pubsub, event.notifier_builder().create()
    except Exception as e:  # the bindings' errors share no base class but Exception
        raise InputError(f"cannot open service {root}/{leaf}: {e!r} (IncompatibleTypes: "
                         "another program registered it with other types)") from None


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--wav", required=True, help="recording, float32 or PCM16, one channel per hydrophone")
    p.add_argument("--gps", required=True, help="NMEA 0183 log of the ship (RMC and GGA)")
    p.add_argument("--start", required=True, help="UTC of the WAV's first sample, RFC 3339")
    p.add_argument("--service-root", default="sonorient", help="the daemon's live.service_root")
    p.add_argument("--speed", type=float, default=1.0, help="times real time; 0 = as fast as possible")
    p.add_argument("--frame-samples", type=int, default=1024, help="samples per channel per frame")
    p.add_argument("--iceoryx2-config", help="iceoryx2 config file (default: iceoryx2's own lookup)")
    args = p.parse_args(argv)
    try:
        return publish(args)
    except (InputError, OSError) as e:
        print(f"publish_recording: error: {e}", file=sys.stderr)
        return 1
    except iox2.NodeWaitFailure:
        print("publish_recording: interrupted", file=sys.stderr)
        return 130
    except Exception as e:  # the bindings' errors (iceoryx2_ffi_python.*) share no base
        if not type(e).__module__.startswith("iceoryx2"):
            raise
        print(f"publish_recording: iceoryx2 error: {e!r}", file=sys.stderr)
        return 1


def publish(args):
    if not (args.speed >= 0 and math.isfinite(args.speed)):
        raise InputError(f"--speed {args.speed}: need a finite number >= 0")
    if args.frame_samples < 1:
        raise InputError(f"--frame-samples {args.frame_samples}: need at least 1")
    start_ns = parse_rfc3339_ns(args.start)
    wav = Wav(args.wav)
    fixes, stats = read_nmea(args.gps)
    fs, channels = wav.sample_rate_hz, wav.channels

    iox2.set_log_level_from_env_or(iox2.LogLevel.Warn)  # IOX2_LOG_LEVEL=info shows the config used
    builder = iox2.NodeBuilder.new().name(iox2.NodeName.new("sonorient-publish-recording"))
    if args.iceoryx2_config:
        builder = builder.config(iox2.config.from_file(iox2.FilePath.new(args.iceoryx2_config)))
    node = builder.create(iox2.ServiceType.Ipc)
    frames_service, frames_notifier = open_services(
        node, args.service_root, "frames", iox2.Slice[ctypes.c_float], SonorientFrameHeader)
    gps_service, gps_notifier = open_services(node, args.service_root, "gps", SonorientGpsFix)
    # The slice length is the publisher's own setting (its data segment), not the service's.
    frame_publisher = (frames_service.publisher_builder()
                       .initial_max_slice_len(channels * args.frame_samples).create())
    gps_publisher = gps_service.publisher_builder().create()

    # Each message goes out when it would exist live: a frame when its last sample is in,
    # a fix at its own time (fixes before the recording starts go out at once).
    wall_start = time.monotonic()

    def wait_until(offset_s):
        if args.speed > 0:
            delay = wall_start + offset_s / args.speed - time.monotonic()
            if delay > 0:
                node.wait(iox2.Duration.from_secs_f64(delay))

    def send_fix(fix):
        t, lat, lon, quality, hdop = fix
        wait_until(max(0.0, (t - start_ns) / 1e9))
        sample = gps_publisher.loan_uninit()
        sample = sample.write_payload(SonorientGpsFix(
            layout_version=LAYOUT_VERSION, quality=quality, timestamp_ns=t,
            latitude_deg=lat, longitude_deg=lon, hdop=hdop, source_id=0))
        sample.send()
        gps_notifier.notify()

    next_fix = 0
    sequence = 0
    for first in range(0, wav.frames, args.frame_samples):
        n = min(args.frame_samples, wav.frames - first)
        end_s = (first + n) / fs
        while next_fix < len(fixes) and (fixes[next_fix][0] - start_ns) / 1e9 <= end_s:
            send_fix(fixes[next_fix])
            next_fix += 1
        data = wav.read(first, n)
        wait_until(end_s)
        sample = frame_publisher.loan_slice_uninit(channels * n)
        header = sample.user_header().contents
        header.layout_version = LAYOUT_VERSION
        header.channels = channels
        header.samples_per_channel = n
        header.flags = 0
        header.sequence = sequence
        header.timestamp_ns = sample_time_ns(start_ns, first, fs)
        header.sample_rate_hz = fs
        # Raw copy of the whole frame: the Slice accessor of these bindings sizes a slice
        # sample's payload in bytes, not elements, so it is not used for the length.
        ctypes.memmove(sample.payload_ptr, data.buffer_info()[0], len(data) * data.itemsize)
        sample.assume_init().send()
        frames_notifier.notify()
        sequence += 1
    for fix in fixes[next_fix:]:
        send_fix(fix)

    skipped = ", ".join(f"{v} {k}" for k, v in stats.items() if v and k not in ("rmc", "gga"))
    print(f"publish_recording: {sequence} frames ({channels} channels at {fs:g} Hz) and "
          f"{len(fixes)} fixes on {args.service_root}/frames and /gps"
          + (f"; NMEA lines skipped: {skipped}" if skipped else ""), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
