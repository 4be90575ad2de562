//! fruitcount-fuzz: a fuzzing harness on stable Rust for every input the project parses.
//!
//! # How it works
//!
//! 1. **Targets** ([`targets`]): one per reader, each a function of the input's bytes that
//!    calls the project's own reader the way the command line does (text readers get the
//!    bytes as UTF-8, file readers a file of them with the right extension).
//! 2. **Inputs**: the committed corpus (`crates/fuzz/corpus/<target>/`, made by
//!    `fruitcount-fuzz --make-corpus` from the project's own writers and data files), and
//!    mutations of it: 1–8 of bit flips, random or interesting bytes (0, 0xff, 0x7f, 0x80,
//!    little-endian `u32::MAX`), inserted, deleted or duplicated runs, truncation, and splices
//!    of two corpus files. The mutations come from a seeded ChaCha8 stream.
//! 3. **Invariants**, checked for every input ([`check`]): no panic (caught and reported); no
//!    input slower than [`SLOW_S`]; at most [`MAX_ALLOC_BYTES`] allocated at once (counted by
//!    [`alloc::Counting`]), so that a length field cannot make a reader allocate gigabytes;
//!    and an error that names the input (its file, or `fuzz.toml` for text).
//! 4. **Findings** are written to `target/fuzz/findings/<target>/<hash>` with the reason.
//!    A hang past [`HANG_S`] is caught by a watchdog thread, which saves the input and exits.

pub mod alloc;
pub mod targets;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// An input slower than this is a finding, s.
pub const SLOW_S: f64 = 2.0;
/// An input still running after this is a hang: the watchdog saves it and exits, s.
pub const HANG_S: u64 = 20;
/// The most bytes an input may have allocated at once beyond what was in use before it.
pub const MAX_ALLOC_BYTES: usize = 512 << 20;

/// What a target did with an input.
pub type Outcome = Result<(), String>;

/// One reader under test.
#[derive(Clone, Copy)]
pub struct Target {
    /// Its name (the corpus folder's).
    pub name: &'static str,
    /// What an error must contain to name the input (None: the reader takes no name).
    pub names_input: Option<&'static str>,
    /// Runs the reader on the bytes, in `dir` (a scratch folder for file readers).
    pub run: fn(&[u8], &Path) -> Outcome,
}

impl std::fmt::Debug for Target {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name)
    }
}

/// Why an input is a finding.
#[derive(Debug, Clone, PartialEq)]
pub enum Finding {
    /// The reader panicked.
    Panic(String),
    /// It took this long, s.
    Slow(f64),
    /// It allocated this many bytes at once.
    Alloc(usize),
    /// Its error does not name the input.
    Unnamed(String),
}

impl std::fmt::Display for Finding {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Finding::Panic(m) => write!(f, "panic: {m}"),
            Finding::Slow(s) => write!(f, "slow: {s:.2} s"),
            Finding::Alloc(b) => write!(f, "allocated {} MiB at once", b >> 20),
            Finding::Unnamed(m) => write!(f, "an error that does not name the input: {m}"),
        }
    }
}

static PANIC_MESSAGE: Mutex<String> = Mutex::new(String::new());
static CURRENT: Mutex<(Vec<u8>, &'static str, Option<Instant>)> =
    Mutex::new((Vec::new(), "", None));

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

thread_local! {
    /// Whether this thread is running a target inside [`check`].
    static IN_CHECK: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Makes the targets' panics quiet (their message is kept for the finding; other panics, a
/// failing test's, are reported as before) and starts the watchdog.
pub fn install() {
    let before = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if !IN_CHECK.with(std::cell::Cell::get) {
            return before(info);
        }
        let at = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        *lock(&PANIC_MESSAGE) = format!("{msg}{at}");
    }));
    std::thread::spawn(|| {
        loop {
            std::thread::sleep(Duration::from_secs(1));
            let c = lock(&CURRENT);
            if let Some(start) = c.2
                && start.elapsed() > Duration::from_secs(HANG_S)
            {
                let path = save(c.1, &c.0, &format!("hang: over {HANG_S} s"));
                eprintln!("fuzz: {}: a hang; the input is {}", c.1, path.display());
                std::process::exit(3);
            }
        }
    });
}

/// Runs `target` on `input` and checks the invariants.
pub fn check(target: &Target, input: &[u8], dir: &Path) -> Option<Finding> {
    {
        let mut c = lock(&CURRENT);
        c.0.clear();
        c.0.extend_from_slice(input);
        c.1 = target.name;
        c.2 = Some(Instant::now());
    }
    let before = alloc::reset_peak();
    let start = Instant::now();
    IN_CHECK.with(|c| c.set(true));
    let outcome = std::panic::catch_unwind(|| (target.run)(input, dir));
    IN_CHECK.with(|c| c.set(false));
    let took = start.elapsed().as_secs_f64();
    let peak = alloc::peak().saturating_sub(before);
    lock(&CURRENT).2 = None;
    match outcome {
        Err(_) => Some(Finding::Panic(std::mem::take(&mut *lock(&PANIC_MESSAGE)))),
        Ok(_) if took > SLOW_S => Some(Finding::Slow(took)),
        Ok(_) if peak > MAX_ALLOC_BYTES => Some(Finding::Alloc(peak)),
        Ok(Err(e)) => match target.names_input {
            Some(name) if !e.contains(name) => Some(Finding::Unnamed(e)),
            _ => None,
        },
        Ok(Ok(())) => None,
    }
}

fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Where findings go: `target/fuzz/findings` of the workspace.
pub fn findings_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/fuzz/findings")
}

fn save(target: &str, input: &[u8], why: &str) -> PathBuf {
    let dir = findings_dir().join(target);
    let _ = std::fs::create_dir_all(&dir);
    let path = dir.join(format!("{:016x}", fnv(input)));
    let _ = std::fs::write(&path, input);
    let _ = std::fs::write(path.with_extension("txt"), why);
    path
}

/// The committed corpus folder.
pub fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus")
}

/// The corpus of `target`, sorted by name.
///
/// # Errors
/// When its folder cannot be read or is empty.
pub fn corpus(target: &Target) -> Result<Vec<Vec<u8>>, String> {
    let dir = corpus_dir().join(target.name);
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file())
        .collect();
    paths.sort();
    let files: Vec<Vec<u8>> = paths.iter().filter_map(|p| std::fs::read(p).ok()).collect();
    if files.is_empty() {
        return Err(format!("{}: no corpus", dir.display()));
    }
    Ok(files)
}

/// One mutation of a corpus file (1–8 edits, or a splice of two files).
pub fn mutate(corpus: &[Vec<u8>], rng: &mut ChaCha8Rng) -> Vec<u8> {
    let mut v = corpus[rng.random_range(0..corpus.len())].clone();
    for _ in 0..rng.random_range(1..=8) {
        let n = v.len();
        match rng.random_range(0..9) {
            0 if n > 0 => {
                let i = rng.random_range(0..n);
                v[i] ^= 1 << rng.random_range(0..8);
            }
            1 if n > 0 => {
                let i = rng.random_range(0..n);
                v[i] = rng.random();
            }
            2 => {
                let i = rng.random_range(0..=n);
                let k = rng.random_range(1..=16);
                let bytes: Vec<u8> = (0..k).map(|_| rng.random()).collect();
                v.splice(i..i, bytes);
            }
            3 if n > 0 => {
                let i = rng.random_range(0..n);
                let j = (i + rng.random_range(1..=64)).min(n);
                v.drain(i..j);
            }
            4 if n > 0 => {
                let i = rng.random_range(0..n);
                let j = (i + rng.random_range(1..=64)).min(n);
                let run = v[i..j].to_vec();
                let at = rng.random_range(0..=n);
                v.splice(at..at, run);
            }
            5 if n > 0 => {
                let i = rng.random_range(0..n);
                let interesting: [&[u8]; 5] =
                    [&[0], &[0xff], &[0x7f], &[0x80], &[0xff, 0xff, 0xff, 0xff]];
                let w = interesting[rng.random_range(0..interesting.len())];
                for (k, &b) in w.iter().enumerate() {
                    if i + k < v.len() {
                        v[i + k] = b;
                    }
                }
            }
            6 if n > 0 => v.truncate(rng.random_range(0..n)),
            7 => {
                let other = &corpus[rng.random_range(0..corpus.len())];
                let cut = rng.random_range(0..=n);
                let from = rng.random_range(0..=other.len());
                v.truncate(cut);
                v.extend_from_slice(&other[from..]);
            }
            _ if n > 0 => {
                // A decimal number somewhere in text: make it huge, negative or odd.
                let i = rng.random_range(0..n);
                if v[i].is_ascii_digit() {
                    let s: &[u8] = match rng.random_range(0..4) {
                        0 => b"99999999999",
                        1 => b"-1",
                        2 => b"1e308",
                        _ => b"nan",
                    };
                    v.splice(i..i + 1, s.iter().copied());
                }
            }
            _ => {}
        }
    }
    v
}

/// How long or how many inputs a run takes.
#[derive(Debug, Clone, Copy)]
pub enum Budget {
    /// Mutated inputs for this long (after the corpus).
    Time(Duration),
    /// This many mutated inputs (after the corpus).
    Inputs(u64),
}

/// What a run of one target did.
#[derive(Debug, Clone, Default)]
pub struct Run {
    /// Inputs tried (the corpus included).
    pub inputs: u64,
    /// The findings, with where each input was saved.
    pub findings: Vec<(Finding, PathBuf)>,
    /// Wall time, s.
    pub seconds: f64,
}

/// Runs `target` on its corpus, then on mutations within `budget`, from `seed`.
///
/// # Errors
/// A missing corpus; a scratch folder that cannot be made.
pub fn run(target: &Target, budget: Budget, seed: u64) -> Result<Run, String> {
    let corpus = corpus(target)?;
    let dir = std::env::temp_dir().join(format!(
        "fruitcount-fuzz-{}-{}",
        std::process::id(),
        target.name
    ));
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ fnv(target.name.as_bytes()));
    let start = Instant::now();
    let mut out = Run::default();
    let one = |input: &[u8], out: &mut Run| {
        out.inputs += 1;
        if let Some(f) = check(target, input, &dir) {
            let path = save(target.name, input, &f.to_string());
            out.findings.push((f, path));
        }
    };
    for input in &corpus {
        one(input, &mut out);
    }
    let mut k = 0u64;
    loop {
        let more = match budget {
            Budget::Time(d) => start.elapsed() < d,
            Budget::Inputs(n) => k < n,
        };
        if !more {
            break;
        }
        let input = mutate(&corpus, &mut rng);
        one(&input, &mut out);
        k += 1;
    }
    let _ = std::fs::remove_dir_all(&dir);
    out.seconds = start.elapsed().as_secs_f64();
    Ok(out)
}
