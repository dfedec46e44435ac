//! Where files live: the config folder, recent files, autosave/recovery files and the
//! reference models. Model files themselves are read and written by the engine
//! (atomically); this module only decides paths.

use crate::document::Document;
use servoscope_analysis::io::atomic_write;
use servoscope_engine::load::{parse_diagram, to_ron};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Marks the first line of a recovery file; the original path follows.
const RECOVERY_TAG: &str = "// servoscope-recovery-of: ";
const RECENT_MAX: usize = 10;

/// The editor's config folder: `$SERVOSCOPE_CONFIG_DIR`, else the platform's config
/// folder + `servoscope`.
pub fn config_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("SERVOSCOPE_CONFIG_DIR") {
        return PathBuf::from(d);
    }
    let base = std::env::var_os("XDG_CONFIG_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("APPDATA").map(PathBuf::from))
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".config")))
        .unwrap_or_else(std::env::temp_dir);
    base.join("servoscope")
}

/// Recently opened files, newest first, kept in `recent.txt`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Recent {
    pub files: Vec<PathBuf>,
}

impl Recent {
    pub fn load(dir: &Path) -> Self {
        let text = std::fs::read_to_string(dir.join("recent.txt")).unwrap_or_default();
        Recent {
            files: text
                .lines()
                .filter(|l| !l.trim().is_empty())
                .map(PathBuf::from)
                .collect(),
        }
    }
    /// Puts `path` first and saves the list (failures to save are ignored: it is a convenience).
    pub fn push(&mut self, dir: &Path, path: &Path) {
        let path = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
        self.files.retain(|p| p != &path);
        self.files.insert(0, path);
        self.files.truncate(RECENT_MAX);
        let text: String = self
            .files
            .iter()
            .map(|p| format!("{}\n", p.display()))
            .collect();
        let _ = std::fs::create_dir_all(dir);
        let _ = atomic_write(&dir.join("recent.txt"), text.as_bytes());
    }
}

/// A recovery file found at start-up.
#[derive(Clone, Debug, PartialEq)]
pub struct Recovery {
    pub file: PathBuf,
    /// The model file it was autosaved from, if it had one.
    pub original: Option<PathBuf>,
    /// When it was written.
    pub saved: Option<std::time::SystemTime>,
}

fn recovery_dir(config: &Path) -> PathBuf {
    config.join("recovery")
}

/// The recovery file of the document with session-unique `id`.
pub fn recovery_path(config: &Path, id: u64) -> PathBuf {
    recovery_dir(config).join(format!("autosave-{}-{id}.ron", std::process::id()))
}

/// Writes the document's recovery file atomically.
pub fn write_recovery(file: &Path, doc: &Document) -> Result<(), String> {
    let mut d = doc.diagram.clone();
    let original = doc
        .path
        .as_ref()
        .map(|p| p.display().to_string())
        .unwrap_or_default();
    d.header = format!("{RECOVERY_TAG}{original}\n{}", d.header);
    let text = to_ron(&d).map_err(|e| e.to_string())?;
    if let Some(parent) = file.parent() {
        std::fs::create_dir_all(parent).map_err(|e| format!("{}: {e}", parent.display()))?;
    }
    atomic_write(file, text.as_bytes()).map_err(|e| e.to_string())
}

/// Recovery files left by an earlier session (one that ended with unsaved work).
pub fn list_recoveries(config: &Path) -> Vec<Recovery> {
    let Ok(entries) = std::fs::read_dir(recovery_dir(config)) else {
        return Vec::new();
    };
    let mut out: Vec<Recovery> = entries
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "ron"))
        .map(|file| {
            let first = std::fs::read_to_string(&file)
                .ok()
                .and_then(|t| t.lines().next().map(str::to_string))
                .unwrap_or_default();
            let original = first
                .strip_prefix(RECOVERY_TAG)
                .filter(|s| !s.trim().is_empty())
                .map(|s| PathBuf::from(s.trim()));
            let saved = std::fs::metadata(&file).and_then(|m| m.modified()).ok();
            Recovery {
                file,
                original,
                saved,
            }
        })
        .collect();
    out.sort_by(|a, b| a.file.cmp(&b.file));
    out
}

/// Opens a recovery file as an unsaved document of its original file, and removes it.
pub fn recover(r: &Recovery) -> Result<Document, String> {
    let text =
        std::fs::read_to_string(&r.file).map_err(|e| format!("{}: {e}", r.file.display()))?;
    let mut d = parse_diagram(&text, &r.file.display().to_string()).map_err(|e| e.to_string())?;
    d.header = d
        .header
        .lines()
        .filter(|l| !l.starts_with(RECOVERY_TAG))
        .map(|l| format!("{l}\n"))
        .collect();
    let mut doc = Document::new(d, r.original.clone());
    doc.dirty = true;
    let _ = std::fs::remove_file(&r.file);
    Ok(doc)
}

/// Throws a recovery file away.
pub fn discard(r: &Recovery) {
    let _ = std::fs::remove_file(&r.file);
}

/// When to autosave: at most once per `interval`, and only documents changed since.
#[derive(Debug)]
pub struct Autosave {
    pub interval: Duration,
    last: Instant,
}

impl Autosave {
    pub fn new(interval: Duration) -> Self {
        Autosave {
            interval,
            last: Instant::now(),
        }
    }
    /// True once per interval.
    pub fn due(&mut self, now: Instant) -> bool {
        if now.duration_since(self.last) >= self.interval {
            self.last = now;
            true
        } else {
            false
        }
    }
}

/// The reference models folder (`models/` of the repository): `$SERVOSCOPE_MODELS`, a
/// `models` folder in the current directory or above, or the one next to the sources.
pub fn models_dir() -> Option<PathBuf> {
    if let Some(d) = std::env::var_os("SERVOSCOPE_MODELS") {
        return Some(PathBuf::from(d));
    }
    let cwd = std::env::current_dir().ok();
    let from_cwd = cwd
        .iter()
        .flat_map(|c| c.ancestors())
        .map(|a| a.join("models"))
        .find(|m| m.is_dir());
    from_cwd.or_else(|| {
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
        src.is_dir().then_some(src)
    })
}

/// The `.ron` models of the reference folder, sorted.
pub fn reference_models() -> Vec<PathBuf> {
    let Some(dir) = models_dir() else {
        return Vec::new();
    };
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "ron"))
        .collect();
    v.sort();
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::edit::add_block;

    #[test]
    fn recovery_round_trip_keeps_path_and_edits() {
        let cfg = tempfile::tempdir().unwrap();
        let mut doc = Document::new(Default::default(), Some("/tmp/model.ron".into()));
        doc.diagram.header = "// my header\n".into();
        doc.edit(|d| add_block(d, "gain", (3.0, 4.0)));
        let file = recovery_path(cfg.path(), 7);
        write_recovery(&file, &doc).unwrap();
        let found = list_recoveries(cfg.path());
        assert_eq!(found.len(), 1);
        assert_eq!(
            found[0].original.as_deref(),
            Some(Path::new("/tmp/model.ron"))
        );
        let back = recover(&found[0]).unwrap();
        assert!(back.dirty);
        assert_eq!(back.diagram.layout["gain1"], (3.0, 4.0));
        assert_eq!(back.diagram.header, "// my header\n");
        assert!(
            list_recoveries(cfg.path()).is_empty(),
            "recovered file is removed"
        );
    }

    #[test]
    fn recent_files_are_unique_newest_first() {
        let cfg = tempfile::tempdir().unwrap();
        let mut r = Recent::default();
        r.push(cfg.path(), Path::new("/nonexistent/a.ron"));
        r.push(cfg.path(), Path::new("/nonexistent/b.ron"));
        r.push(cfg.path(), Path::new("/nonexistent/a.ron"));
        assert_eq!(Recent::load(cfg.path()).files, r.files);
        assert_eq!(r.files[0], Path::new("/nonexistent/a.ron"));
        assert_eq!(r.files.len(), 2);
    }

    #[test]
    fn autosave_fires_once_per_interval() {
        let mut a = Autosave::new(Duration::from_secs(5));
        let t0 = Instant::now();
        assert!(!a.due(t0));
        assert!(a.due(t0 + Duration::from_secs(6)));
        assert!(!a.due(t0 + Duration::from_secs(7)));
    }
}
