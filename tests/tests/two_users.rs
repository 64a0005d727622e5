//! Two local users at once: each user has their own iceoryx2 root
//! (`/tmp/iceoryx2-<uid>/`), so a second user's processes do not fail with
//! `cannot create node "monitor": NodeCreationFailure::InternalError` on the first user's
//! root; a run id that the other user's run already has in `/dev/shm` is refused with a
//! clear message instead of colliding.
//!
//! Needs root (to start processes as `nobody`, uid 65534); as another user the tests print
//! that they were skipped and pass.

use std::fs;
use std::os::unix::fs::PermissionsExt;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use shared_types::service::{ROOT_ENV, RunId, SHM_DIR, make_node, run_resource_paths};
use tests::bins::{bin, bin_dir};
use tests::scratch::{Done, Scratch, run_flags, wait_within};

/// `nobody` / `nogroup` on Debian and Ubuntu.
const NOBODY: u32 = 65534;

const LIMIT: Duration = Duration::from_secs(120);

fn is_root() -> bool {
    // SAFETY: geteuid has no preconditions and cannot fail.
    unsafe { libc::geteuid() == 0 }
}

/// Whether user `nobody` may run `exe`: every folder above it searchable by others, the
/// file readable and executable by others.
fn others_may_run(exe: &Path) -> bool {
    let mode = |p: &Path| fs::metadata(p).map(|m| m.permissions().mode()).unwrap_or(0);
    mode(exe) & 0o005 == 0o005 && exe.ancestors().skip(1).all(|d| mode(d) & 0o001 != 0)
}

/// The folder holding `cosim`, `plant`, `guidance` and `monitor` where `nobody` can run
/// them: the build folder itself if it is reachable, else copies in `s`.
/// A scratch folder `tag` and the binaries for nobody, when this test runs as root (it
/// starts processes as nobody); otherwise `None`, and the test is skipped.
fn as_root(tag: &str) -> Option<(Scratch, PathBuf)> {
    if !is_root() {
        println!("skipped: needs root to start processes as nobody (uid {NOBODY})");
        return None;
    }
    let s = Scratch::new(tag);
    let bins = bins_for_nobody(&s);
    Some((s, bins))
}

fn bins_for_nobody(s: &Scratch) -> PathBuf {
    let names = ["cosim", "plant", "guidance", "monitor"];
    let exes: Vec<PathBuf> = names.iter().map(|n| bin(n)).collect();
    if exes.iter().all(|e| others_may_run(e)) {
        return bin_dir();
    }
    let d = s.path("bin");
    fs::create_dir_all(&d).unwrap();
    fs::set_permissions(&d, fs::Permissions::from_mode(0o755)).unwrap();
    for (n, e) in names.iter().zip(&exes) {
        fs::copy(e, d.join(n)).unwrap();
        fs::set_permissions(d.join(n), fs::Permissions::from_mode(0o755)).unwrap();
    }
    assert!(
        others_may_run(&d.join("cosim")),
        "{} not reachable",
        d.display()
    );
    d
}

/// A folder owned by `nobody` in the scratch folder.
fn nobody_dir(s: &Scratch, name: &str) -> PathBuf {
    let d = s.path(name);
    fs::create_dir_all(&d).unwrap();
    std::os::unix::fs::chown(&d, Some(NOBODY), Some(NOBODY)).unwrap();
    d
}

/// `exe args` as `nobody` (or as this user), stdout and stderr to files in `logs`; the
/// iceoryx2 root is left to each user's default.
fn command(exe: &Path, args: &[&str], as_nobody: bool, logs: &Path, name: &str) -> Command {
    let mut c = Command::new(exe);
    c.args(args)
        .env_remove(ROOT_ENV)
        .stdin(Stdio::null())
        .stdout(fs::File::create(logs.join(format!("{name}.stdout"))).unwrap())
        .stderr(fs::File::create(logs.join(format!("{name}.stderr"))).unwrap());
    if as_nobody {
        c.uid(NOBODY).gid(NOBODY);
    }
    c
}

/// Runs a prepared command to its end (killed after [`LIMIT`]).
fn finish(mut c: Command, logs: &Path, name: &str) -> Done {
    let start = Instant::now();
    let mut child = c
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {name}: {e}"));
    let status = wait_within(&mut child, start, LIMIT, name);
    let read =
        |ext: &str| fs::read_to_string(logs.join(format!("{name}.{ext}"))).unwrap_or_default();
    Done {
        name: name.to_owned(),
        status,
        stdout: read("stdout"),
        stderr: read("stderr"),
        took: start.elapsed(),
    }
}

/// Removes (as root) whatever `nobody`'s run `run` left in `/dev/shm` and `nobody`'s
/// iceoryx2 root, when dropped: the scratch folder's cleanup works on this user's files only.
struct NobodysRun(RunId);

impl Drop for NobodysRun {
    fn drop(&mut self) {
        for f in nobodys_files(&self.0) {
            let _ = fs::remove_file(f);
        }
    }
}

/// Files of run `run` in `/dev/shm` and in `/tmp/iceoryx2-65534/` (3 levels deep).
fn nobodys_files(run: &RunId) -> Vec<PathBuf> {
    fn walk(dir: &Path, prefix: &str, depth: usize, out: &mut Vec<PathBuf>) {
        for e in fs::read_dir(dir).into_iter().flatten().flatten() {
            let path = e.path();
            if e.file_name().to_string_lossy().starts_with(prefix) {
                out.push(path);
            } else if depth > 0 && e.file_type().is_ok_and(|t| t.is_dir()) {
                walk(&path, prefix, depth - 1, out);
            }
        }
    }
    let mut out = Vec::new();
    walk(Path::new(SHM_DIR), &run.prefix(), 0, &mut out);
    walk(
        Path::new(&format!("/tmp/iceoryx2-{NOBODY}/")),
        &run.prefix(),
        3,
        &mut out,
    );
    out
}

fn check_flight(d: &Done, out: &Path) {
    assert!(d.status.success(), "{}", d.show());
    let pj: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("plant.json")).unwrap()).unwrap();
    assert_eq!(pj["complete"], true, "{}: {pj:#}", d.name);
    assert_eq!(
        tests::logs::assert_no_iceoryx2_noise(out),
        3,
        "{}: process logs",
        d.name
    );
}

/// A lockstep flight of `nobody` and one of root at the same time (different run ids): both
/// complete, each under its own iceoryx2 root, and nothing of either run stays behind.
#[test]
fn two_users_fly_lockstep_at_the_same_time() {
    let _slot = tests::cpu::lockstep_slot();
    let Some((mut s, bins)) = as_root("twousers") else {
        return;
    };
    let mine = s.run("root");
    let theirs = s.run("nobody");
    let _guard = NobodysRun(theirs.clone());
    let their_dir = nobody_dir(&s, "nobody");
    let my_out = s.path("root-out");
    let their_out = their_dir.join("out");
    let flight = |run: &RunId, out: &Path, nobody: bool, logs: &Path, name: &str| {
        let args = [
            vec!["run"],
            run_flags(run, out, "lockstep"),
            vec!["--quiet"],
        ]
        .concat();
        command(&bins.join("cosim"), &args, nobody, logs, name)
    };
    let a = flight(&theirs, &their_out, true, &their_dir, "cosim-nobody");
    let b = flight(&mine, &my_out, false, &s.dir, "cosim-root");
    let (their_done, my_done) = std::thread::scope(|sc| {
        let t = sc.spawn(|| finish(a, &their_dir, "cosim-nobody"));
        let m = sc.spawn(|| finish(b, &s.dir, "cosim-root"));
        (t.join().unwrap(), m.join().unwrap())
    });
    println!(
        "nobody's flight {:.2} s, root's {:.2} s",
        their_done.took.as_secs_f64(),
        my_done.took.as_secs_f64()
    );
    check_flight(&their_done, &their_out);
    check_flight(&my_done, &my_out);
    // nobody's files were nobody's: the run folder...
    use std::os::unix::fs::MetadataExt;
    assert_eq!(
        fs::metadata(their_out.join("plant.json")).unwrap().uid(),
        NOBODY
    );
    // ...and the iceoryx2 root.
    let their_root = PathBuf::from(format!("/tmp/iceoryx2-{NOBODY}/"));
    let m = fs::metadata(&their_root).unwrap();
    assert_eq!(m.uid(), NOBODY, "{}", their_root.display());
    // Both launchers removed their runs' files.
    assert!(
        nobodys_files(&theirs).is_empty(),
        "{:?}",
        nobodys_files(&theirs)
    );
    assert!(
        run_resource_paths(&mine).is_empty(),
        "{:?}",
        run_resource_paths(&mine)
    );
}

/// A run id that root's live run has in `/dev/shm` is refused to `nobody` at the start,
/// with exit status 2 and one line naming the other user, instead of colliding.
#[test]
fn a_run_id_of_another_users_run_is_refused() {
    let _slot = tests::cpu::lockstep_slot();
    let Some((mut s, bins)) = as_root("sameid") else {
        return;
    };
    let run = s.run("same");
    let _guard = NobodysRun(run.clone());
    let their_dir = nobody_dir(&s, "nobody");
    let out = their_dir.join("out");
    // Root's run: a live node (its files in /dev/shm are root's).
    let holder = make_node(&run, "probe").unwrap();
    let args = run_flags(&run, &out, "lockstep");
    let d = finish(
        command(&bins.join("plant"), &args, true, &their_dir, "plant-nobody"),
        &their_dir,
        "plant-nobody",
    );
    drop(holder);
    d.assert_refused_with(&format!(
        "plant: --run-id: run {run} is in use by another user (uid 0 owns its files in /dev/shm); pick another run id"
    ));
    assert!(nobodys_files(&run).iter().all(|f| {
        use std::os::unix::fs::MetadataExt;
        fs::metadata(f).is_ok_and(|m| m.uid() != NOBODY)
    }));
}
