//! deploy/INTERFACE.md against the code, wherever a test can tell: the sections the code
//! cites exist; section 4 has every key of config/default.toml and no other; section 6
//! has every message, field and size of deploy/include/sonorient.h (which
//! `wire_header.rs` holds to src/wire.rs) and every service; section 5 names the files a
//! recording is made of and the CSV columns and manifest keys `src/record` writes.

use crate::common;

use std::collections::BTreeSet;
use std::mem::size_of;
use std::path::Path;

use sonorient::config::Config;
use sonorient::record::index::{FIXES_FILE, FIXES_HEADER, FRAMES_FILE, FRAMES_HEADER, NMEA_FILE};
use sonorient::record::manifest::MANIFEST_FILE;
use sonorient::record::RecordingWriter;
use sonorient::wire::*;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn read(path: &str) -> String {
    std::fs::read_to_string(Path::new(ROOT).join(path)).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn doc() -> String {
    read("deploy/INTERFACE.md")
}

/// The text of the part of `text` under the heading line `heading` (exactly), up to the
/// next heading of the same or a higher level.
fn part<'a>(text: &'a str, heading: &str) -> &'a str {
    let level = heading.split(' ').next().unwrap().len();
    let start = text
        .find(&format!("\n{heading}\n"))
        .unwrap_or_else(|| panic!("no heading `{heading}`"))
        + heading.len()
        + 2;
    let rest = &text[start..];
    let end = rest
        .lines()
        .scan(0, |offset, line| {
            let at = *offset;
            *offset += line.len() + 1;
            Some((at, line))
        })
        .find(|(_, line)| {
            let hashes = line.chars().take_while(|&c| c == '#').count();
            hashes > 0 && hashes <= level && line[hashes..].starts_with(' ')
        })
        .map_or(rest.len(), |(at, _)| at);
    &rest[..end]
}

/// Section `n` of the document.
fn section(text: &str, n: u32) -> &str {
    let heading = text
        .lines()
        .find(|l| l.starts_with(&format!("## {n}. ")))
        .unwrap_or_else(|| panic!("no section {n}"));
    part(text, heading)
}

/// The first table after `marker` in `text`.
fn table_after<'a>(text: &'a str, marker: &str) -> &'a str {
    let at = text.find(marker).unwrap_or_else(|| panic!("no `{marker}`"));
    let rest = &text[at..];
    let start = rest
        .find("\n|")
        .unwrap_or_else(|| panic!("no table after `{marker}`"))
        + 1;
    let rest = &rest[start..];
    let end = rest.find("\n\n").unwrap_or(rest.len());
    &rest[..end]
}

/// The first cells of the table rows of `text`, where they are `code`.
fn first_cells(text: &str) -> Vec<String> {
    text.lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split('`').next())
        .map(str::to_string)
        .collect()
}

#[test]
fn the_sections_are_those_the_code_cites() {
    let text = doc();
    let headings: Vec<&str> = text.lines().filter(|l| l.starts_with("## ")).collect();
    assert_eq!(
        headings,
        [
            "## 1. Geometry and angles",
            "## 2. Signals",
            "## 3. Time",
            "## 4. Config keys",
            "## 5. Recordings",
            "## 6. Wire formats",
            "## 7. The live page (HTTP)",
        ]
    );
    // Every "INTERFACE.md section N" (or "sections N and M") in the source names one.
    let mut cited = BTreeSet::new();
    let mut files = vec![Path::new(ROOT).join("src")];
    while let Some(path) = files.pop() {
        if path.is_dir() {
            files.extend(std::fs::read_dir(&path).unwrap().map(|e| e.unwrap().path()));
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap_or_default();
        for (at, _) in text.match_indices("INTERFACE.md section") {
            let after = &text[at + "INTERFACE.md section".len()..];
            let after = after.strip_prefix('s').unwrap_or(after);
            let words: Vec<&str> = after.split_whitespace().take(3).collect();
            for w in words {
                let digits: String = w.chars().take_while(char::is_ascii_digit).collect();
                if let Ok(n) = digits.parse::<u32>() {
                    cited.insert((n, path.display().to_string()));
                }
            }
        }
    }
    assert!(cited.len() > 10, "{cited:?}");
    for (n, file) in &cited {
        assert!((1..=6).contains(n), "{file} cites section {n}");
    }
}

#[test]
fn section_4_has_every_config_key_and_no_other() {
    let text = doc();
    let keys = section(&text, 4);
    let default: toml::Table = toml::from_str(&read("config/default.toml")).unwrap();
    // The shipped file is the built-in default.
    let parsed: Config = toml::from_str(&read("config/default.toml")).unwrap();
    assert_eq!(parsed, Config::default());
    let documented_tables: Vec<&str> = keys
        .lines()
        .filter_map(|l| l.strip_prefix("### `["))
        .filter_map(|l| l.strip_suffix("]`"))
        .collect();
    let shipped_tables: Vec<&str> = default.keys().map(String::as_str).collect();
    assert_eq!(
        documented_tables.iter().collect::<BTreeSet<_>>(),
        shipped_tables.iter().collect::<BTreeSet<_>>()
    );
    for (table, value) in &default {
        let shipped: BTreeSet<String> = value
            .as_table()
            .unwrap_or_else(|| panic!("[{table}] is a table"))
            .keys()
            .cloned()
            .collect();
        let rows = first_cells(part(keys, &format!("### `[{table}]`")));
        let documented: BTreeSet<String> = rows.iter().cloned().collect();
        assert_eq!(rows.len(), documented.len(), "[{table}]: a key twice");
        assert_eq!(
            shipped.difference(&documented).collect::<Vec<_>>(),
            Vec::<&String>::new(),
            "[{table}]: in config/default.toml, not in INTERFACE.md section 4"
        );
        assert_eq!(
            documented.difference(&shipped).collect::<Vec<_>>(),
            Vec::<&String>::new(),
            "[{table}]: in INTERFACE.md section 4, not in config/default.toml"
        );
    }
}

/// (struct, fields in order) of every `typedef struct` in the C header.
fn header_structs() -> Vec<(String, Vec<String>)> {
    let header = read("deploy/include/sonorient.h");
    let mut structs = Vec::new();
    let mut current: Option<(String, Vec<String>)> = None;
    for line in header.lines() {
        let code = line.split("/*").next().unwrap().trim();
        if let Some(name) = code
            .strip_prefix("typedef struct ")
            .and_then(|l| l.strip_suffix('{'))
        {
            current = Some((name.trim().to_string(), Vec::new()));
        } else if code.starts_with('}') {
            structs.extend(current.take());
        } else if let (Some((_, fields)), Some(decl)) = (current.as_mut(), code.strip_suffix(';')) {
            let name = decl.split_whitespace().last().unwrap();
            fields.push(name.split('[').next().unwrap().to_string());
        }
    }
    structs
}

#[test]
fn section_6_has_every_message_field_size_and_service() {
    let text = doc();
    let wire = section(&text, 6);
    let sizes = [
        ("SonorientFrameHeader", size_of::<SonorientFrameHeader>()),
        ("SonorientGpsFix", size_of::<SonorientGpsFix>()),
        ("SonorientBearing", size_of::<SonorientBearing>()),
        (
            "SonorientFrequencyEstimate",
            size_of::<SonorientFrequencyEstimate>(),
        ),
        ("SonorientOrientation", size_of::<SonorientOrientation>()),
        ("SonorientStatus", size_of::<SonorientStatus>()),
        (
            "SonorientFrequencyDetail",
            size_of::<SonorientFrequencyDetail>(),
        ),
        (
            "SonorientEstimateDetail",
            size_of::<SonorientEstimateDetail>(),
        ),
        ("SonorientTrafficShip", size_of::<SonorientTrafficShip>()),
        ("SonorientTraffic", size_of::<SonorientTraffic>()),
    ];
    let structs = header_structs();
    assert_eq!(
        structs.iter().map(|(s, _)| s.as_str()).collect::<Vec<_>>(),
        sizes.iter().map(|(s, _)| *s).collect::<Vec<_>>(),
        "the header's structs"
    );
    for ((name, fields), (_, size)) in structs.iter().zip(sizes) {
        let message = part(wire, &format!("### `{name}`"));
        assert_eq!(
            &first_cells(message),
            fields,
            "{name}: the fields of INTERFACE.md section 6 against deploy/include/sonorient.h"
        );
        assert!(
            message.contains(&format!("; {size} bytes.")),
            "{name} is {size} bytes: {message}"
        );
    }
    // The per-frequency array's length, and the layout version.
    assert!(wire.contains(&format!("SonorientFrequencyEstimate[{MAX_FREQUENCIES}]")));
    assert!(wire.contains(&format!("`layout_version` = {LAYOUT_VERSION}")));
    assert!(wire.contains(&format!(
        "`layout_version` = {ESTIMATE_DETAIL_LAYOUT_VERSION}\n(`ESTIMATE_DETAIL_LAYOUT_VERSION`"
    )));
    // Every service of the header's table, by its leaf under the service root.
    let header = read("deploy/include/sonorient.h");
    let leaves: Vec<&str> = header
        .lines()
        .filter_map(|l| l.trim_start_matches([' ', '*']).strip_prefix("sonorient/"))
        .filter_map(|l| l.split_whitespace().next())
        .collect();
    assert_eq!(
        leaves,
        [
            "frames",
            "gps",
            "bearings",
            "orientation",
            "status",
            "estimate_detail",
            "traffic"
        ]
    );
    let services = first_cells(part(wire, "### Services"));
    let expected: Vec<String> = leaves
        .iter()
        .map(|l| format!("{{service_root}}/{l}"))
        .collect();
    assert_eq!(services, expected);
    // The name the code builds them with.
    let config = Config::default();
    assert_eq!(config.live.service("frames"), "sonorient/frames");
    assert!(wire.contains("\"sonorient\" by default (so `sonorient/frames`)"));
    // The poll interval a subscriber keeps.
    assert_eq!(sonorient::live::ingest::POLL_INTERVAL.as_millis(), 50);
    assert!(wire.contains("at least every 50 ms"));
}

#[test]
fn section_5_names_the_files_and_columns_of_a_recording() {
    let text = doc();
    let recordings = section(&text, 5);
    let directory = part(
        recordings,
        "### The recording directory `sonorient record` writes",
    );
    // A recording of one frame and one fix, as the recorder writes it.
    let dir = common::scratch();
    let rec = dir.path().join("rec");
    let mut config = Config::default();
    config.array.channels = 2;
    let mut writer = RecordingWriter::create(&rec, &config).unwrap();
    let header = SonorientFrameHeader {
        channels: 2,
        samples_per_channel: 4,
        timestamp_ns: 1_780_308_000_000_000_000,
        sample_rate_hz: 4096.0,
        ..SonorientFrameHeader::default()
    };
    writer.frame(&header, &[0.0; 8], 1).unwrap();
    writer
        .fix(&SonorientGpsFix {
            layout_version: LAYOUT_VERSION,
            quality: 1,
            timestamp_ns: 1_780_308_000_000_000_000,
            latitude_deg: 54.6,
            longitude_deg: 18.8,
            hdop: 1.0,
            source_id: 0,
        })
        .unwrap();
    writer.finish().unwrap();
    let mut written: Vec<String> = std::fs::read_dir(&rec)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    written.sort();
    assert_eq!(
        written,
        [
            "chunk-000000.wav",
            FIXES_FILE,
            NMEA_FILE,
            FRAMES_FILE,
            MANIFEST_FILE
        ]
    );
    let files = first_cells(table_after(directory, "| file |"));
    assert_eq!(
        files,
        [
            "chunk-NNNNNN.wav",
            FRAMES_FILE,
            FIXES_FILE,
            NMEA_FILE,
            MANIFEST_FILE
        ]
    );
    // The CSV columns, in order.
    let columns =
        |csv_header: &str| -> Vec<String> { csv_header.split(',').map(str::to_string).collect() };
    assert_eq!(
        first_cells(table_after(directory, "`frames.csv` columns:")),
        columns(FRAMES_HEADER)
    );
    assert_eq!(
        first_cells(table_after(directory, "`fixes.csv` columns:")),
        columns(FIXES_HEADER)
    );
    for (file, header) in [(FRAMES_FILE, FRAMES_HEADER), (FIXES_FILE, FIXES_HEADER)] {
        let text = std::fs::read_to_string(rec.join(file)).unwrap();
        assert_eq!(text.lines().next(), Some(header), "{file}");
    }
    // The manifest's keys, and each chunk's.
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(rec.join(MANIFEST_FILE)).unwrap()).unwrap();
    let keys: Vec<String> = manifest.as_object().unwrap().keys().cloned().collect();
    let documented = first_cells(table_after(directory, "`manifest.json` keys:"));
    assert_eq!(
        keys.iter().collect::<BTreeSet<_>>(),
        documented.iter().collect::<BTreeSet<_>>()
    );
    let chunks_row = directory
        .lines()
        .find(|l| l.starts_with("| `chunks` |"))
        .unwrap();
    for key in manifest["chunks"][0].as_object().unwrap().keys() {
        assert!(chunks_row.contains(&format!("`{key}`")), "chunks[].{key}");
    }
}
