//! The recorded input of `replay` and `bench`, from their flags: a recording directory
//! (`--recording DIR`) or a WAV with its start time and NMEA log (`--wav --start --gps`).

use std::path::PathBuf;

use super::CliError;
use crate::replay::ReplayInput;

/// Data recorded earlier, to replay.
#[derive(Debug, Clone)]
pub enum Recorded {
    /// A WAV of frames, the UTC time of its first sample and the ship's NMEA log.
    Wav(ReplayInput),
    /// A directory written by `sonorient record`.
    Recording(PathBuf),
}

/// The recorded input the flags name, or None when they name none (bench: the generated
/// workload). `--recording` wins over `--wav` (clap keeps them apart anyway).
pub fn recorded(
    recording: Option<PathBuf>,
    wav: Option<PathBuf>,
    start: Option<&str>,
    gps: Option<PathBuf>,
) -> Result<Option<Recorded>, CliError> {
    if let Some(dir) = recording {
        return Ok(Some(Recorded::Recording(dir)));
    }
    let Some(wav) = wav else {
        return Ok(None);
    };
    let (Some(start), Some(gps)) = (start, gps) else {
        return Err(CliError::Flags(format!(
            "--wav {} needs --start (the UTC time of its first sample) and --gps (the \
             ship's NMEA log), or --ais (an AIS log: ships of opportunity)",
            wav.display()
        )));
    };
    let start_ns = crate::base::time::parse_rfc3339_ns(start).map_err(CliError::Start)?;
    Ok(Some(Recorded::Wav(ReplayInput { wav, start_ns, gps })))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_wav_flags_become_an_input_with_the_start_in_ns() {
        let r = recorded(
            None,
            Some("a.wav".into()),
            Some("2026-06-01T10:00:00Z"),
            Some("a.nmea".into()),
        )
        .unwrap();
        let Some(Recorded::Wav(input)) = r else {
            panic!("{r:?}");
        };
        // 2026-06-01 is day 20605 of the Unix epoch; 10 h later.
        assert_eq!(input.start_ns, (20_605 * 86_400 + 36_000) * 1_000_000_000);
        assert_eq!(input.gps, PathBuf::from("a.nmea"));
    }

    #[test]
    fn missing_or_bad_flags_are_named() {
        assert!(recorded(None, None, None, None).unwrap().is_none());
        let e = recorded(None, Some("a.wav".into()), None, Some("g".into())).unwrap_err();
        assert!(e.to_string().contains("--start"), "{e}");
        let e = recorded(None, Some("a.wav".into()), Some("noon"), Some("g".into())).unwrap_err();
        assert!(
            e.to_string().contains("--start") && e.to_string().contains("noon"),
            "{e}"
        );
        let r = recorded(Some("rec".into()), None, None, None).unwrap();
        assert!(
            matches!(r, Some(Recorded::Recording(d)) if d.as_path() == std::path::Path::new("rec"))
        );
    }
}
