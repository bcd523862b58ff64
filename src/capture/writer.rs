//! Recording a scope capture shot by shot: data files first, then `capture.json` naming them,
//! each written atomically, so the bundle on disk is valid after every step; and the steps every
//! kind of bundle shares (starting the folder, the copy of an imported source, the manifest).

use super::atomic::write_file;
use super::manifest::{
    CaptureKind, FORMAT_NAME, FORMAT_VERSION, Imported, Provenance, RecordedError, ScopeManifest,
    ShotRecord, shot_file_names, source_copy_name,
};
use super::{CaptureError, FireRecord, MANIFEST_FILE, PulserRecord, sha256_hex, utc_now_rfc3339};
use crate::device::scope::{Dialect, InstrumentError, ScopeSettings, Waveform};
use crate::device::scpi::Identity;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub struct CaptureWriter {
    dir: PathBuf,
    manifest: ScopeManifest,
}

/// Check, before an instrument is opened, that `dir` can become a new bundle: it holds no
/// capture yet, and the nearest folder that exists on the way to it is a folder where files can
/// be created (a probe through the atomic writer, removed at once). Nothing is created.
pub fn check_bundle_target(dir: &Path) -> Result<(), CaptureError> {
    if dir.join(MANIFEST_FILE).exists() {
        return Err(CaptureError::Exists {
            path: dir.to_path_buf(),
        });
    }
    let mut existing = dir;
    while !existing.exists() {
        match existing.parent() {
            Some(parent) if !parent.as_os_str().is_empty() => existing = parent,
            _ => {
                existing = Path::new(".");
                break;
            }
        }
    }
    if !existing.is_dir() {
        return Err(CaptureError::Refused {
            path: dir.to_path_buf(),
            problem: format!(
                "cannot be a capture folder: {} is not a folder",
                existing.display()
            ),
        });
    }
    crate::files::AtomicFile::create(&existing.join(MANIFEST_FILE))
        .map(drop)
        .map_err(|e| CaptureError::Io {
            path: dir.to_path_buf(),
            action: "cannot create the capture's files",
            source: e.source,
        })
}

/// Create the bundle's folder, refusing one that already holds a capture.
pub(crate) fn start_bundle(dir: &Path) -> Result<(), CaptureError> {
    if dir.join(MANIFEST_FILE).exists() {
        return Err(CaptureError::Exists {
            path: dir.to_path_buf(),
        });
    }
    std::fs::create_dir_all(dir).map_err(|source| CaptureError::Io {
        path: dir.to_path_buf(),
        action: "creating the capture folder",
        source,
    })
}

/// Write the copy of an imported source (`source.<ext>`, named by the importer) and return its
/// record with the copy's name filled in.
pub(crate) fn write_source_copy(
    dir: &Path,
    mut imported: Imported,
    bytes: &[u8],
) -> Result<Imported, CaptureError> {
    let name = source_copy_name(&imported.importer).ok_or_else(|| CaptureError::Refused {
        path: dir.to_path_buf(),
        problem: format!("{:?} is not an importer", imported.importer),
    })?;
    write_file(dir, name, bytes)?;
    imported.source_sha256 = sha256_hex(bytes);
    imported.source_bytes = bytes.len() as u64;
    imported.source_copy = name.to_string();
    Ok(imported)
}

/// `capture.json`: pretty JSON and a final newline, written atomically.
pub(crate) fn write_manifest_json<T: serde::Serialize>(
    dir: &Path,
    manifest: &T,
) -> Result<(), CaptureError> {
    // Streamed, not built as one string: a long live capture's manifest runs to tens of MB.
    super::atomic::write_file_with(dir, MANIFEST_FILE, |out| {
        serde_json::to_writer_pretty(&mut *out, manifest).map_err(std::io::Error::other)?;
        std::io::Write::write_all(out, b"\n")
    })
}

impl CaptureWriter {
    /// Start a bundle in `dir` (created if needed; refused if it already holds a capture) and
    /// write its `capture.json` with no shots, `complete: false`.
    pub fn create(
        dir: &Path,
        resource: &str,
        instrument: Identity,
        dialect: Dialect,
        settings: ScopeSettings,
        shots_requested: u32,
        simulated: Option<Provenance>,
    ) -> Result<CaptureWriter, CaptureError> {
        start_bundle(dir)?;
        let manifest = ScopeManifest {
            format: FORMAT_NAME.to_string(),
            format_version: FORMAT_VERSION,
            kind: CaptureKind::Scope,
            tool_version: env!("CARGO_PKG_VERSION").to_string(),
            complete: false,
            interruption: None,
            shots_requested,
            started_utc: utc_now_rfc3339(),
            ended_utc: None,
            resource: resource.to_string(),
            instrument,
            dialect: Some(dialect),
            settings: Some(settings),
            requested_settings: None,
            instrument_errors: Vec::new(),
            simulated,
            imported: None,
            pulser: None,
            shots: Vec::new(),
        };
        let writer = CaptureWriter {
            dir: dir.to_path_buf(),
            manifest,
        };
        writer.write_manifest()?;
        Ok(writer)
    }

    /// Start the bundle of an imported scope capture: the source's copy first, then a
    /// `capture.json` with no shots. The source names no dialect or settings, so there are none.
    pub fn create_imported(
        dir: &Path,
        instrument: Identity,
        imported: Imported,
        source_bytes: &[u8],
        shots_requested: u32,
    ) -> Result<CaptureWriter, CaptureError> {
        start_bundle(dir)?;
        let imported = write_source_copy(dir, imported, source_bytes)?;
        let manifest = ScopeManifest {
            format: FORMAT_NAME.to_string(),
            format_version: FORMAT_VERSION,
            kind: CaptureKind::Scope,
            tool_version: env!("CARGO_PKG_VERSION").to_string(),
            complete: false,
            interruption: None,
            shots_requested,
            started_utc: utc_now_rfc3339(),
            ended_utc: None,
            resource: format!("import:{}:{}", imported.importer, imported.source),
            instrument,
            dialect: None,
            settings: None,
            requested_settings: None,
            instrument_errors: Vec::new(),
            simulated: None,
            imported: Some(imported),
            pulser: None,
            shots: Vec::new(),
        };
        let writer = CaptureWriter {
            dir: dir.to_path_buf(),
            manifest,
        };
        writer.write_manifest()?;
        Ok(writer)
    }

    pub fn manifest(&self) -> &ScopeManifest {
        &self.manifest
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Add one shot: its CSV and raw bytes, then the manifest that lists them.
    pub fn add_shot(&mut self, waveform: &Waveform) -> Result<(), CaptureError> {
        self.add_shot_record(waveform, None, None)
    }

    /// [`add_shot`](Self::add_shot) for an imported channel with a name of its own.
    pub fn add_named_shot(
        &mut self,
        waveform: &Waveform,
        channel_name: Option<String>,
    ) -> Result<(), CaptureError> {
        self.add_shot_record(waveform, channel_name, None)
    }

    /// Record the rig that fires every shot of this capture (before the first shot).
    pub fn set_pulser(&mut self, pulser: PulserRecord) -> Result<(), CaptureError> {
        if !self.manifest.shots.is_empty() {
            return Err(CaptureError::Refused {
                path: self.dir.clone(),
                problem: "the pulser is recorded before the first shot".to_string(),
            });
        }
        self.manifest.pulser = Some(pulser);
        self.write_manifest()
    }

    /// [`add_shot`](Self::add_shot) for a shot the recorded pulser lit with `fire`: the shot
    /// and its burst are listed together or not at all.
    pub fn add_fired_shot(
        &mut self,
        waveform: &Waveform,
        fire: FireRecord,
    ) -> Result<(), CaptureError> {
        if self.manifest.pulser.is_none() {
            return Err(CaptureError::Refused {
                path: self.dir.clone(),
                problem: "a fired shot needs the pulser recorded first".to_string(),
            });
        }
        self.add_shot_record(waveform, None, Some(fire))
    }

    fn add_shot_record(
        &mut self,
        waveform: &Waveform,
        channel_name: Option<String>,
        fire: Option<FireRecord>,
    ) -> Result<(), CaptureError> {
        let index = self.manifest.shots.len() as u32 + 1;
        let (csv_name, bin_name) = shot_file_names(index);
        let csv = waveform_csv(waveform);
        write_file(&self.dir, &csv_name, csv.as_bytes())?;
        write_file(&self.dir, &bin_name, &waveform.raw)?;
        self.manifest.shots.push(ShotRecord {
            index,
            acquired_utc: utc_now_rfc3339(),
            channel: waveform.channel,
            points: waveform.len(),
            t0_s: waveform.t0_s,
            dt_s: waveform.dt_s,
            sample_rate_hz: waveform.sample_rate_hz(),
            units: waveform.units.clone(),
            encoding: waveform.encoding,
            formula: waveform.formula,
            preamble: waveform.preamble_text.clone(),
            channel_name,
            fire,
            csv_sha256: sha256_hex(csv.as_bytes()),
            csv: csv_name,
            bin_sha256: sha256_hex(&waveform.raw),
            bin: bin_name,
        });
        self.write_manifest()
    }

    /// Record what the capture asked for, when the instrument applied other settings (those
    /// given to [`create`](Self::create)).
    pub fn set_requested_settings(&mut self, requested: ScopeSettings) -> Result<(), CaptureError> {
        if self.manifest.settings != Some(requested) {
            self.manifest.requested_settings = Some(requested);
            self.write_manifest()?;
        }
        Ok(())
    }

    /// Record the instrument's errors read after shot `after_shot`.
    pub fn add_instrument_errors(
        &mut self,
        after_shot: u32,
        errors: &[InstrumentError],
    ) -> Result<(), CaptureError> {
        if errors.is_empty() {
            return Ok(());
        }
        self.manifest
            .instrument_errors
            .extend(errors.iter().map(|e| RecordedError {
                after_shot,
                code: e.code,
                message: e.message.clone(),
            }));
        self.write_manifest()
    }

    /// The number of shots requested, for a capture whose length was not known when it began
    /// (a duration, or until Ctrl-C): set to the shots taken when it ends.
    pub fn set_shots_requested(&mut self, shots: u32) {
        self.manifest.shots_requested = shots;
    }

    /// Mark the capture complete (every requested shot taken) and close it.
    pub fn finish(mut self) -> Result<ScopeManifest, CaptureError> {
        self.manifest.complete = self.manifest.shots.len() as u32 == self.manifest.shots_requested;
        if !self.manifest.complete {
            self.manifest.interruption = Some(format!(
                "{} of {} shots taken",
                self.manifest.shots.len(),
                self.manifest.shots_requested
            ));
        }
        self.manifest.ended_utc = Some(utc_now_rfc3339());
        self.write_manifest()?;
        Ok(self.manifest)
    }

    /// Close an interrupted capture: every shot so far kept, `complete: false`, and why.
    pub fn abandon(mut self, why: &str) -> Result<ScopeManifest, CaptureError> {
        self.manifest.complete = false;
        self.manifest.interruption = Some(why.to_string());
        self.manifest.ended_utc = Some(utc_now_rfc3339());
        self.write_manifest()?;
        Ok(self.manifest)
    }

    fn write_manifest(&self) -> Result<(), CaptureError> {
        write_manifest_json(&self.dir, &self.manifest)
    }
}

/// `t_s,value_v` rows; both columns in Rust's shortest round-trip form, so a reader gets back
/// exactly the numbers written.
pub(crate) fn waveform_csv(waveform: &Waveform) -> String {
    let mut csv = String::with_capacity(waveform.len() * 24 + 16);
    csv.push_str("t_s,value_v\n");
    for (i, v) in waveform.volts.iter().enumerate() {
        let _ = writeln!(csv, "{:e},{v}", waveform.time_s(i));
    }
    csv
}
