//! chain.jsonl written while a run goes, on a thread of its own.
//!
//! The simulated ledger runs on one thread, so while it works the other cores are idle; the
//! export of the chain (replaying each block, rendering its transactions' text, writing
//! hundreds of megabytes at 10,000 robots) fits in that idle time. `navchain sim` starts a
//! [`ChainStream`] before its run, the in-process ledger hands it each block as the block
//! becomes final, and [`crate::output::write_all`] waits for the rest at the end instead of
//! writing the whole chain then. The file's bytes are those of
//! [`crate::team_ledger::LedgerRecord::write_chain_jsonl`].
//!
//! The writer pauses while the robots sign ([`ChainStream::pause`]): the signing runs on every
//! core, and it is the run's crypto floor (timings.json `signing`), so the writer must not take
//! a core from it. Its work comes in short units (the text of [`PAUSE_EVERY`] transactions,
//! the replay of a block, a megabyte of writing); a pause waits for the unit under way to end
//! (before the signing's clock starts) and holds the next one back until it is dropped.
//!
//! The lines go to `chain.jsonl.partial`, renamed `chain.jsonl` once the last block is written:
//! a run that fails midway leaves no chain.jsonl that looks complete.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use navchain_core::Hash;
use navchain_ledger::block::CertifiedBlock;
use navchain_ledger::export::Exporter;
use navchain_ledger::state::State;
use navchain_ledger::verify::Verified;

use crate::error::SimError;

/// Transactions the writer renders in one unit of work (between two looks at the pause).
pub const PAUSE_EVERY: usize = 512;

/// Bytes the writer writes in one unit of work.
const WRITE_UNIT: usize = 1 << 20;

/// What the writer is handed.
enum Input {
    Genesis(Box<State>),
    Block(Verified<CertifiedBlock>),
}

/// The pauses held, and whether the writer is in a unit of work.
#[derive(Default)]
struct Gate {
    state: Mutex<GateState>,
    changed: Condvar,
    /// Set when the stream is dropped unfinished (the run failed): the writer stops.
    abandoned: AtomicBool,
}

#[derive(Default)]
struct GateState {
    paused: u32,
    working: bool,
}

impl Gate {
    fn lock(&self) -> MutexGuard<'_, GateState> {
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn wait_while<'a>(
        &'a self,
        mut state: MutexGuard<'a, GateState>,
        blocked: impl Fn(&GateState) -> bool,
    ) -> MutexGuard<'a, GateState> {
        while blocked(&state) {
            state = self
                .changed
                .wait(state)
                .unwrap_or_else(PoisonError::into_inner);
        }
        state
    }

    /// Runs one unit of work once no pause is held; returns its result and how long it
    /// waited first.
    fn work<T>(&self, unit: impl FnOnce() -> T) -> (T, Duration) {
        /// Ends the unit even if it unwinds, so that a pause never waits for a dead writer.
        struct Working<'a>(&'a Gate);
        impl Drop for Working<'_> {
            fn drop(&mut self) {
                self.0.lock().working = false;
                self.0.changed.notify_all();
            }
        }
        let clock = Instant::now();
        self.wait_while(self.lock(), |s| s.paused > 0).working = true;
        let working = Working(self);
        let waited = clock.elapsed();
        let done = unit();
        drop(working);
        (done, waited)
    }
}

/// The writer's side that the run holds: cheap to clone, every clone feeds the same file.
#[derive(Clone)]
pub struct ChainStream {
    inner: Arc<Inner>,
}

struct Inner {
    gate: Arc<Gate>,
    /// Cleared by [`ChainStream::finish`].
    input: Mutex<Option<Sender<Input>>>,
    handed: Mutex<Handed>,
    worker: Mutex<Option<JoinHandle<Result<Duration, SimError>>>>,
    partial: PathBuf,
    path: PathBuf,
}

impl Drop for Inner {
    /// A stream dropped unfinished (the run failed): the writer stops, and its partial file
    /// goes.
    fn drop(&mut self) {
        let worker = self
            .worker
            .get_mut()
            .unwrap_or_else(PoisonError::into_inner)
            .take();
        let Some(worker) = worker else {
            return;
        };
        self.gate.abandoned.store(true, Ordering::Relaxed);
        self.input
            .get_mut()
            .unwrap_or_else(PoisonError::into_inner)
            .take();
        let _ = worker.join();
        let _ = std::fs::remove_file(&self.partial);
    }
}

/// What the run's side handed the writer so far.
#[derive(Default)]
struct Handed {
    genesis: bool,
    blocks: usize,
    /// The hash of the last block.
    last: Option<Hash>,
}

/// While held, the writer renders nothing (see [`ChainStream::pause`]).
pub struct Paused {
    gate: Arc<Gate>,
}

impl Drop for Paused {
    fn drop(&mut self) {
        let mut state = self.gate.lock();
        state.paused = state.paused.saturating_sub(1);
        drop(state);
        self.gate.changed.notify_all();
    }
}

/// What the writer did, for timings.json.
#[derive(Clone, Copy, Debug)]
pub struct Streamed {
    /// Time the writer spent rendering and writing, over the whole run (its waits for pauses
    /// left out).
    pub busy: Duration,
}

impl ChainStream {
    /// Creates `dir` (if needed) and `dir/chain.jsonl.partial`, and starts the writer. The
    /// ledger hands it the genesis state ([`ChainStream::genesis`]) and then every final
    /// block in order ([`ChainStream::block`]).
    pub fn create(dir: &Path) -> Result<ChainStream, SimError> {
        std::fs::create_dir_all(dir).map_err(|error| SimError::output(dir, error))?;
        let path = dir.join("chain.jsonl");
        let partial = dir.join("chain.jsonl.partial");
        let file =
            std::fs::File::create(&partial).map_err(|error| SimError::output(&partial, error))?;
        let gate = Arc::new(Gate::default());
        let (sender, inbox) = channel();
        let worker = {
            let gate = Arc::clone(&gate);
            let partial = partial.clone();
            std::thread::Builder::new()
                .name("chain.jsonl".into())
                .spawn(move || write_lines(&partial, file, &inbox, &gate))
                .map_err(|error| SimError::output(dir, error))?
        };
        Ok(ChainStream {
            inner: Arc::new(Inner {
                gate,
                input: Mutex::new(Some(sender)),
                handed: Mutex::new(Handed::default()),
                worker: Mutex::new(Some(worker)),
                partial,
                path,
            }),
        })
    }

    fn send(&self, input: Input) {
        let sender = self
            .inner
            .input
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        // A writer that stopped on an error reports it at `finish`.
        if let Some(sender) = sender.as_ref() {
            let _ = sender.send(input);
        }
    }

    fn handed(&self) -> MutexGuard<'_, Handed> {
        self.inner
            .handed
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
    }

    /// The state the chain starts from (once, before the first block; later calls are
    /// ignored).
    pub fn genesis(&self, state: &State) {
        {
            let mut handed = self.handed();
            if handed.genesis {
                return;
            }
            handed.genesis = true;
        }
        self.send(Input::Genesis(Box::new(state.clone())));
    }

    /// The next final block (shares its transactions; nothing large is copied).
    pub fn block(&self, certified: &Verified<CertifiedBlock>) {
        {
            let mut handed = self.handed();
            handed.blocks += 1;
            handed.last = Some(certified.block.hash());
        }
        self.send(Input::Block(certified.clone()));
    }

    /// Holds the writer until the returned guard drops: waits for its unit of work under way
    /// to end, and keeps it from starting another.
    pub fn pause(&self) -> Paused {
        let gate = &self.inner.gate;
        let mut state = gate.lock();
        state.paused += 1;
        drop(gate.wait_while(state, |s| s.working));
        Paused {
            gate: Arc::clone(gate),
        }
    }

    fn worker(&self) -> MutexGuard<'_, Option<JoinHandle<Result<Duration, SimError>>>> {
        self.inner
            .worker
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
    }

    fn finished_already(&self) -> SimError {
        SimError::output(&self.inner.path, "its writer was finished already")
    }

    /// Hands in what of the run's final chain (`genesis`, then `chain`) was not handed in
    /// yet, waits for the writer, and renames the file chain.jsonl. Fails if the blocks handed
    /// in are not the start of `chain`, or on the writer's first error (the partial file is
    /// then removed).
    pub fn finish(
        &self,
        genesis: &State,
        chain: &[Verified<CertifiedBlock>],
    ) -> Result<Streamed, SimError> {
        if self.worker().is_none() {
            return Err(self.finished_already());
        }
        self.genesis(genesis);
        let (handed, last) = {
            let handed = self.handed();
            (handed.blocks, handed.last)
        };
        let matches = match handed.checked_sub(1) {
            None => true,
            Some(at) => chain.get(at).map(|c| c.block.hash()) == last,
        };
        if !matches {
            return Err(SimError::output(
                &self.inner.path,
                format!("the {handed} blocks written while the run went are not its chain's"),
            ));
        }
        for certified in chain.get(handed..).unwrap_or(&[]) {
            self.block(certified);
        }
        self.inner
            .input
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .take();
        let worker = self.worker().take();
        let Some(worker) = worker else {
            return Err(self.finished_already());
        };
        let written = worker.join().unwrap_or_else(|_| {
            Err(SimError::output(
                &self.inner.partial,
                "the thread writing it stopped",
            ))
        });
        let busy = match written {
            Ok(busy) => busy,
            Err(error) => {
                let _ = std::fs::remove_file(&self.inner.partial);
                return Err(error);
            }
        };
        std::fs::rename(&self.inner.partial, &self.inner.path)
            .map_err(|error| SimError::output(&self.inner.path, error))?;
        Ok(Streamed { busy })
    }
}

/// One block's line and newline, unit by unit; returns the time spent in its units.
fn write_block(
    out: &mut impl Write,
    path: &Path,
    exporter: &mut Exporter,
    certified: &Verified<CertifiedBlock>,
    gate: &Gate,
) -> (Result<(), SimError>, Duration) {
    let clock = Instant::now();
    let waited = std::cell::Cell::new(Duration::ZERO);
    let work = |unit: &mut dyn FnMut() -> Result<(), SimError>| -> Result<(), SimError> {
        if gate.abandoned.load(Ordering::Relaxed) {
            return Err(SimError::output(path, "the run stopped"));
        }
        let (done, wait) = gate.work(unit);
        waited.set(waited.get() + wait);
        done
    };
    let (block, certificate) = certified.clone().into_parts();
    let export = |error: navchain_ledger::error::LedgerError| {
        crate::team_ledger::export_failed(certified.block.height(), &error)
    };
    let render =
        |count: usize, text: &(dyn Fn(usize) -> navchain_ledger::error::Result<String> + Sync)| {
            let mut texts = Vec::with_capacity(count);
            for start in (0..count).step_by(PAUSE_EVERY) {
                let end = count.min(start + PAUSE_EVERY);
                let (chunk, wait) = gate.work(|| (start..end).map(text).collect::<Vec<_>>());
                waited.set(waited.get() + wait);
                texts.extend(chunk);
            }
            texts
        };
    let written = (|| {
        let line = exporter
            .render_with(&block, Some(&certificate), &render)
            .map_err(export)?;
        work(&mut || exporter.apply(&block).map_err(export))?;
        for piece in line.as_bytes().chunks(WRITE_UNIT) {
            work(&mut || out.write_all(piece).map_err(|e| SimError::output(path, e)))?;
        }
        work(&mut || out.write_all(b"\n").map_err(|e| SimError::output(path, e)))
    })();
    (written, clock.elapsed().saturating_sub(waited.get()))
}

/// The writer: the genesis state, then one line per block until the run's side hangs up.
/// After an error it only drains its inbox, and returns the error.
fn write_lines(
    path: &Path,
    file: std::fs::File,
    inbox: &Receiver<Input>,
    gate: &Gate,
) -> Result<Duration, SimError> {
    let mut out = std::io::BufWriter::with_capacity(1 << 20, file);
    let mut exporter: Option<Exporter> = None;
    let mut busy = Duration::ZERO;
    let mut failed: Option<SimError> = None;
    for input in inbox {
        if gate.abandoned.load(Ordering::Relaxed) {
            return Ok(busy);
        }
        if failed.is_some() {
            continue;
        }
        match input {
            Input::Genesis(state) => exporter = Some(Exporter::new(*state)),
            Input::Block(certified) => {
                let Some(exporter) = exporter.as_mut() else {
                    failed = Some(SimError::output(path, "a block came before the genesis"));
                    continue;
                };
                let (written, spent) = write_block(&mut out, path, exporter, &certified, gate);
                busy += spent;
                failed = written.err();
            }
        }
    }
    if let Some(error) = failed {
        return Err(error);
    }
    out.flush().map_err(|error| SimError::output(path, error))?;
    Ok(busy)
}
