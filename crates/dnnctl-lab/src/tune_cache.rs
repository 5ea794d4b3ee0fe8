//! The tuned reference rows (`PID tuned`, `PID tuned+FF`) cached per vehicle. Their grids fly
//! about 600 training flights, about three quarters of an evaluation's time, and give the same
//! gains every time for the same vehicle: so they are kept in a cache directory, one JSON file
//! per key, and searched again only when the key changes.
//!
//! The key is everything the search depends on: the training flights' simulator settings
//! (vehicle, disturbances, timing, noise seed), the PID the search starts from, the hover, both
//! grids, and the program that searched (its version and the SHA-256 of its executable, so that
//! a rebuilt simulator never reads gains another build found). The file is named by the key's
//! SHA-256 and holds the key itself, checked on reading; it is written atomically. A file that
//! does not parse or holds another key is searched again and replaced; stale files of old keys
//! stay until the directory is removed (it only ever holds these files).
//!
//! Runs may share a cache at once (the test binaries' evaluations do): a miss takes an
//! exclusive lock on the directory and reads again before searching, so two runs that miss the
//! same key search it once, the second reading what the first wrote (and a reader never sees
//! half a file: it is renamed into place). Searches of different keys wait for each other too;
//! each uses every core already.

use std::path::{Path, PathBuf};

use dnnctl_dataset::{sha256_file, sha256_hex};
use dnnctl_sim::pid::PidGains;
use dnnctl_sim::sim::SimConfig;
use serde::{Deserialize, Serialize};

use crate::error::{LabError, Result};
use crate::parallel::Runner;
use crate::preview_pid::Tuned;

/// The `format` of a cache file.
const FORMAT: &str = "dnnctl-tuned-cache";

/// Where tuned gains are kept, and which build of the program they belong to.
#[derive(Debug, Clone)]
pub struct TuneCache {
    pub dir: PathBuf,
    /// Identifies the program that tunes (a rebuilt one does not read another's gains).
    pub build: String,
}

impl TuneCache {
    /// A cache in `dir` for the running executable (its SHA-256).
    pub fn for_this_program(dir: PathBuf) -> Result<TuneCache> {
        let exe = std::env::current_exe().map_err(|e| LabError::TuneCache {
            path: PathBuf::from("the running program"),
            what: format!("cannot find the executable: {e}"),
        })?;
        let (build, _) = sha256_file(&exe).map_err(|e| LabError::TuneCache {
            path: exe.clone(),
            what: format!("cannot read the executable: {e}"),
        })?;
        Ok(TuneCache { dir, build })
    }

    /// The file of `key`.
    fn path(&self, key: &serde_json::Value) -> PathBuf {
        let hash = sha256_hex(key.to_string().as_bytes());
        self.dir.join(format!("tuned-{}.json", &hash[..16]))
    }
}

/// One cache file: the key it was searched for and what the search found.
#[derive(Serialize, Deserialize)]
struct Entry {
    format: String,
    key: serde_json::Value,
    tuned: Tuned,
}

/// The key of a search on `base`'s vehicle from `start`, after a hover of `hover_s`.
fn key(
    cache: &TuneCache,
    base: &SimConfig,
    start: &PidGains,
    hover_s: f64,
) -> Result<serde_json::Value> {
    let training = crate::flying::training_flights(base, hover_s)?.config;
    Ok(serde_json::json!({
        "dnnctl_version": env!("CARGO_PKG_VERSION"),
        "build_sha256": cache.build,
        "training_sim": training,
        "start_gains": start,
        "hover_s": hover_s,
        "pid_grid": dnnctl_sim::tune::grid(),
        "feedforward_grid": crate::preview_pid::grid(),
    }))
}

/// The cached gains of `key`, if its file is there, parses and holds that key.
fn read(path: &Path, key: &serde_json::Value) -> Option<Tuned> {
    let text = std::fs::read_to_string(path).ok()?;
    let entry: Entry = serde_json::from_str(&text).ok()?;
    (entry.format == FORMAT && &entry.key == key).then_some(entry.tuned)
}

/// [`crate::preview_pid::tune`], read from `cache` when it holds this search, else searched
/// and written there; without a cache, searched.
pub fn tune_cached(
    base: &SimConfig,
    start: &PidGains,
    hover_s: f64,
    cache: Option<&TuneCache>,
    runner: Runner<'_>,
) -> Result<Tuned> {
    let Some(cache) = cache else {
        return crate::preview_pid::tune(base, start, hover_s, runner);
    };
    let key = key(cache, base, start, hover_s)?;
    cached_or_searched(cache, key, || {
        crate::preview_pid::tune(base, start, hover_s, runner)
    })
}

/// The gains cached under `key`, else those of `search`, written there. A miss searches under
/// the cache directory's lock and reads once more after taking it, so that concurrent misses of one key
/// search once.
fn cached_or_searched(
    cache: &TuneCache,
    key: serde_json::Value,
    search: impl FnOnce() -> Result<Tuned>,
) -> Result<Tuned> {
    let path = cache.path(&key);
    if let Some(tuned) = read(&path, &key) {
        return Ok(tuned);
    }
    std::fs::create_dir_all(&cache.dir).map_err(|e| LabError::TuneCache {
        path: cache.dir.clone(),
        what: format!("cannot create the directory: {e}"),
    })?;
    let _lock = lock(&cache.dir)?;
    if let Some(tuned) = read(&path, &key) {
        return Ok(tuned);
    }
    let tuned = search()?;
    let entry = Entry {
        format: FORMAT.into(),
        key,
        tuned,
    };
    let json = serde_json::to_string_pretty(&entry)? + "\n";
    dnnctl_io::write_file(&path, json.as_bytes())?;
    Ok(tuned)
}

/// The directory `dir` opened and locked exclusively, waiting for another holder; unlocked
/// when dropped. Where the file system cannot lock, opened unlocked (two misses then search
/// twice, each writing a whole file).
fn lock(dir: &Path) -> Result<std::fs::File> {
    let file = std::fs::File::open(dir).map_err(|e| LabError::TuneCache {
        path: dir.to_path_buf(),
        what: format!("cannot open the directory to lock it: {e}"),
    })?;
    // Best effort: an unlocked file only costs a second search, never a damaged entry.
    let _ = file.lock();
    Ok(file)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cache(dir: &Path) -> TuneCache {
        TuneCache {
            dir: dir.join("tuned"),
            build: "test".into(),
        }
    }

    /// The key changes with the vehicle, the start gains and the build, not with what the
    /// evaluation flies after the training flights (its duration).
    #[test]
    fn the_key_follows_the_vehicle_and_the_build() {
        let dir = tempfile::tempdir().unwrap();
        let c = cache(dir.path());
        let base = SimConfig::default();
        let start = PidGains::default();
        let k = key(&c, &base, &start, 5.0).unwrap();
        let longer = SimConfig {
            duration_s: 300.0,
            ..base
        };
        assert_eq!(key(&c, &longer, &start, 5.0).unwrap(), k);
        let mut heavier = base;
        heavier.vehicle.mass_kg *= 1.1;
        assert_ne!(key(&c, &heavier, &start, 5.0).unwrap(), k);
        assert_ne!(key(&c, &base, &start, 4.0).unwrap(), k);
        let other = TuneCache {
            build: "other".into(),
            ..c.clone()
        };
        assert_ne!(key(&other, &base, &start, 5.0).unwrap(), k);
        assert_ne!(
            c.path(&k),
            other.path(&key(&other, &base, &start, 5.0).unwrap())
        );
    }

    /// A file that does not parse or holds another key is not read.
    #[test]
    fn a_damaged_or_foreign_file_is_not_read() {
        let dir = tempfile::tempdir().unwrap();
        let c = cache(dir.path());
        let k = key(&c, &SimConfig::default(), &PidGains::default(), 5.0).unwrap();
        let path = dir.path().join("x.json");
        std::fs::write(&path, "{ not json").unwrap();
        assert!(read(&path, &k).is_none());
        let entry = Entry {
            format: FORMAT.into(),
            key: serde_json::json!({"other": 1}),
            tuned: Tuned {
                pid: PidGains::default(),
                feedforward: crate::preview_pid::grid()[0],
            },
        };
        std::fs::write(&path, serde_json::to_string(&entry).unwrap()).unwrap();
        assert!(read(&path, &k).is_none());
        let entry = Entry {
            key: k.clone(),
            ..entry
        };
        std::fs::write(&path, serde_json::to_string(&entry).unwrap()).unwrap();
        assert_eq!(read(&path, &k), Some(entry.tuned));
    }

    /// The search's gains are the cached ones: searched once (a miss, written), then read
    /// (a hit, the same gains to the bit); a file holding this key is what is returned (the
    /// search does not run); a changed vehicle has another file, so it is searched.
    #[test]
    fn the_cache_returns_what_the_search_found_and_a_changed_vehicle_searches_again() {
        let dir = tempfile::tempdir().unwrap();
        let c = cache(dir.path());
        let base = SimConfig::default();
        let start = PidGains::default();
        let runner = Runner::silent();
        let searched = tune_cached(&base, &start, 5.0, Some(&c), runner).unwrap();
        let k = key(&c, &base, &start, 5.0).unwrap();
        assert!(c.path(&k).is_file());
        let read_back = tune_cached(&base, &start, 5.0, Some(&c), runner).unwrap();
        assert_eq!(read_back, searched);
        // A planted entry under this key is returned as it is: the search did not run.
        let mut planted = searched;
        planted.feedforward.preview_s = 123.0;
        let entry = Entry {
            format: FORMAT.into(),
            key: k.clone(),
            tuned: planted,
        };
        std::fs::write(c.path(&k), serde_json::to_string(&entry).unwrap()).unwrap();
        assert_eq!(
            tune_cached(&base, &start, 5.0, Some(&c), runner).unwrap(),
            planted
        );
        let mut heavier = base;
        heavier.disturbances.mass_factor = 1.3;
        let k2 = key(&c, &heavier, &start, 5.0).unwrap();
        assert_ne!(c.path(&k2), c.path(&k));
        assert!(read(&c.path(&k2), &k2).is_none());
    }

    /// Runs that miss the same key at once search it once: the others wait for the lock and
    /// read what the first wrote, the same gains; the file is whole and holds the key.
    #[test]
    fn concurrent_misses_of_one_key_search_once() {
        let dir = tempfile::tempdir().unwrap();
        let c = cache(dir.path());
        let k = key(&c, &SimConfig::default(), &PidGains::default(), 5.0).unwrap();
        let searches = std::sync::atomic::AtomicUsize::new(0);
        let found = Tuned {
            pid: PidGains::default(),
            feedforward: crate::preview_pid::grid()[1],
        };
        let results: Vec<Tuned> = std::thread::scope(|s| {
            let runs: Vec<_> = (0..4)
                .map(|_| {
                    s.spawn(|| {
                        cached_or_searched(&c, k.clone(), || {
                            searches.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                            std::thread::sleep(std::time::Duration::from_millis(300));
                            Ok(found)
                        })
                        .unwrap()
                    })
                })
                .collect();
            runs.into_iter().map(|r| r.join().unwrap()).collect()
        });
        assert_eq!(searches.into_inner(), 1);
        assert!(results.iter().all(|t| *t == found));
        assert_eq!(read(&c.path(&k), &k), Some(found));
    }
}
