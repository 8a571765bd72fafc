//! Helpers for the real-time/IPC integration tests: child processes that are
//! killed when the test ends or hangs, their output collected line by line,
//! unique service prefixes, bounded waits.

use std::io::{BufRead, BufReader, Read};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// A service prefix no other test (or test run) uses.
pub fn unique_prefix(tag: &str) -> String {
    let n = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    format!("test-{tag}-{}-{n}", std::process::id())
}

/// Aborts the whole test process (after killing the registered children) if
/// the test has not finished within its time: no test hangs CI.
pub struct Watchdog {
    pids: Arc<Mutex<Vec<i32>>>,
    done: Arc<Mutex<bool>>,
}

impl Watchdog {
    /// Start the clock of test `name`, after the halfcar binaries are built
    /// (`halfcar_bin`): after a change, a test run alone (`--test NAME`)
    /// builds the other binaries and examples first, which can take longer
    /// than `limit` and was once taken for a hang of the test.
    pub fn new(name: &'static str, limit: Duration) -> Watchdog {
        crate::halfcar_bin();
        let pids: Arc<Mutex<Vec<i32>>> = Arc::default();
        let done: Arc<Mutex<bool>> = Arc::default();
        let (p, d) = (pids.clone(), done.clone());
        std::thread::spawn(move || {
            let start = Instant::now();
            while start.elapsed() < limit {
                std::thread::sleep(Duration::from_millis(50));
                if *d.lock().unwrap() {
                    return;
                }
            }
            // Straight to the process's stderr: the test harness captures
            // `eprintln!` and loses it at the abort.
            use std::io::Write;
            let mut err = std::io::stderr().lock();
            let _ = writeln!(
                err,
                "WATCHDOG: test `{name}` exceeded {limit:?}; killing children and aborting"
            );
            for (thread, (what, since)) in WAITS.lock().unwrap_or_else(|e| e.into_inner()).iter() {
                let _ = writeln!(
                    err,
                    "WATCHDOG: thread `{thread}` waiting for {what} for {:?}",
                    since.elapsed()
                );
            }
            for pid in p.lock().unwrap().iter() {
                // SAFETY: plain kill(2) of a child we started.
                unsafe { libc_kill(*pid, 9) };
            }
            std::process::abort();
        });
        Watchdog { pids, done }
    }

    fn register(&self, pid: u32) {
        self.pids.lock().unwrap().push(pid as i32);
    }
}

impl Drop for Watchdog {
    fn drop(&mut self) {
        *self.done.lock().unwrap() = true;
    }
}

extern "C" {
    #[link_name = "kill"]
    fn libc_kill(pid: i32, sig: i32) -> i32;
}

/// A child process whose stderr lines are collected as they come and whose
/// stdout is read at the end. Killed (SIGKILL) when dropped.
pub struct Proc {
    child: Option<Child>,
    stderr: Arc<Mutex<Vec<String>>>,
    stdout: Arc<Mutex<String>>,
    readers: Vec<std::thread::JoinHandle<()>>,
    pub label: String,
}

impl Proc {
    pub fn spawn(dog: &Watchdog, label: &str, program: &std::path::Path, args: &[String]) -> Proc {
        let mut child = Command::new(program)
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {label} ({}): {e}", program.display()));
        dog.register(child.id());
        let stderr: Arc<Mutex<Vec<String>>> = Arc::default();
        let stdout: Arc<Mutex<String>> = Arc::default();
        let err_pipe = child.stderr.take().unwrap();
        let out_pipe = child.stdout.take().unwrap();
        let (e, o) = (stderr.clone(), stdout.clone());
        let readers = vec![
            std::thread::spawn(move || {
                for line in BufReader::new(err_pipe).lines().map_while(Result::ok) {
                    e.lock().unwrap().push(line);
                }
            }),
            std::thread::spawn(move || {
                let mut s = String::new();
                let _ = BufReader::new(out_pipe).read_to_string(&mut s);
                o.lock().unwrap().push_str(&s);
            }),
        ];
        Proc {
            child: Some(child),
            stderr,
            stdout,
            readers,
            label: label.to_string(),
        }
    }

    /// `halfcar` with `args`.
    pub fn halfcar(dog: &Watchdog, label: &str, args: &[&str]) -> Proc {
        let args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
        Proc::spawn(dog, label, &crate::halfcar_bin(), &args)
    }

    /// A model, `halfcar run --service-prefix <prefix> --no-mlock`, with
    /// `extra` options (e.g. `--json`, `--quiet`, `--lock-step`).
    pub fn model(dog: &Watchdog, prefix: &str, extra: &[&str]) -> Proc {
        let mut args = vec!["run", "--service-prefix", prefix, "--no-mlock"];
        args.extend_from_slice(extra);
        Proc::halfcar(dog, "model", &args)
    }

    pub fn pid(&self) -> u32 {
        self.child.as_ref().map_or(0, |c| c.id())
    }

    /// Stderr lines so far.
    pub fn stderr_lines(&self) -> Vec<String> {
        self.stderr.lock().unwrap().clone()
    }

    /// Wait until a stderr line contains `needle`; panics after `limit`.
    pub fn wait_for_stderr(&self, needle: &str, limit: Duration) -> String {
        let start = Instant::now();
        loop {
            if let Some(l) = self
                .stderr
                .lock()
                .unwrap()
                .iter()
                .find(|l| l.contains(needle))
            {
                return l.clone();
            }
            if start.elapsed() > limit {
                panic!(
                    "{}: no stderr line with `{needle}` within {limit:?}; got:\n{}",
                    self.label,
                    self.stderr_lines().join("\n")
                );
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// Send `sig` (e.g. 9 = SIGKILL, 15 = SIGTERM).
    pub fn signal(&self, sig: i32) {
        // SAFETY: kill(2) of our own child.
        unsafe { libc_kill(self.pid() as i32, sig) };
    }

    /// Wait for exit (bounded); returns (success, stdout, stderr).
    pub fn finish(mut self, limit: Duration) -> (bool, String, String) {
        let mut child = self.child.take().unwrap();
        let start = Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().expect("wait child") {
                break s;
            }
            if start.elapsed() > limit {
                let _ = child.kill();
                let _ = child.wait();
                panic!(
                    "{} did not exit within {limit:?}; stderr:\n{}",
                    self.label,
                    self.stderr_lines().join("\n")
                );
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        for r in self.readers.drain(..) {
            let _ = r.join();
        }
        let out = self.stdout.lock().unwrap().clone();
        let err = self.stderr_lines().join("\n");
        (status.success(), out, err)
    }

    /// Wait for a successful exit and parse stdout as JSON.
    pub fn json(self, limit: Duration) -> serde_json::Value {
        let label = self.label.clone();
        let (ok, out, err) = self.finish(limit);
        assert!(ok, "{label} failed; stderr:\n{err}\nstdout:\n{out}");
        serde_json::from_str(&out)
            .unwrap_or_else(|e| panic!("{label}: stdout is not JSON ({e}):\n{out}\nstderr:\n{err}"))
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// What each test thread waits for in `wait_until` now, and since when
/// (the watchdog prints it when it aborts).
static WAITS: Mutex<std::collections::BTreeMap<String, (String, Instant)>> =
    Mutex::new(std::collections::BTreeMap::new());

/// Poll `f` until it returns `Some`, at most `limit`.
pub fn wait_until<T>(what: &str, limit: Duration, mut f: impl FnMut() -> Option<T>) -> T {
    let start = Instant::now();
    let thread = std::thread::current().name().unwrap_or("?").to_string();
    let waits = |entry: Option<(String, Instant)>| {
        let mut w = WAITS.lock().unwrap_or_else(|e| e.into_inner());
        match entry {
            Some(e) => w.insert(thread.clone(), e),
            None => w.remove(&thread),
        };
    };
    waits(Some((what.to_string(), start)));
    loop {
        if let Some(v) = f() {
            waits(None);
            return v;
        }
        if start.elapsed() > limit {
            panic!("timed out after {limit:?} waiting for {what}");
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Generous bound for anything that should take milliseconds: these are
/// hang guards, not timing assertions (the VM can stall for seconds).
pub const PATIENCE: Duration = Duration::from_secs(15);
