//! Many environments stepped in parallel, with automatic resets.
//!
//! World `i`'s episode `e` is reset with the seed [`episode_seed`]`(base_seed, i, e)`, so
//! the results depend only on the base seed and the actions, never on the number of threads.
//!
//! The worlds live in a small pool of our own: the calling thread and `threads - 1` helper
//! threads take worlds one at a time from a shared counter until none is left. A world's
//! step takes a few microseconds, less than waking a parked thread costs on a virtual
//! machine, so an idle helper first spins for [`VecEnv::DEFAULT_SPIN`] (the gap between two
//! steps of a busy loop) and only then parks; a learner that runs between steps finds the
//! helper asleep and the core free.

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::config::EnvConfig;
use crate::env::{EnvError, EnvSource, NavEnv, Observation, Step};

/// The reset seed of world `world`'s episode `episode` (a SplitMix64 mix of the three).
pub fn episode_seed(base_seed: u64, world: usize, episode: u64) -> u64 {
    let mut z = base_seed
        ^ (world as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ episode.wrapping_mul(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// One world's result of a vectorised step.
#[derive(Debug, Clone, PartialEq)]
pub struct VecStep {
    /// The step as the world took it (its observation is the episode's last when it ended).
    pub step: Step,
    /// When the episode ended: the first observation of the next one, already reset.
    pub reset_observation: Option<Observation>,
    /// The robot's pose `(x, y, heading)` right after the step (before any reset).
    pub pose: [f32; 3],
}

/// What a world is asked to do in the current round.
#[derive(Debug, Clone, Copy)]
enum Command {
    /// Start episode 0.
    Reset,
    /// Take this action, then reset if the episode ended.
    Step([f32; 2]),
    /// Start the next episode now.
    Next,
    /// Leave the world as it is this round.
    Idle,
}

/// What a world did in a round.
#[derive(Debug)]
enum Outcome {
    Reset(Observation),
    Step(VecStep),
    Idle,
}

/// One world and its mailbox.
#[derive(Debug)]
struct Slot {
    env: NavEnv,
    episode: u64,
    command: Command,
    outcome: Option<Result<Outcome, EnvError>>,
}

impl Slot {
    fn run(&mut self, world: usize, base_seed: u64) {
        let outcome = match self.command {
            Command::Reset => {
                self.episode = 0;
                self.env
                    .reset(episode_seed(base_seed, world, 0))
                    .map(Outcome::Reset)
            }
            Command::Step(action) => self.step(action, world, base_seed).map(Outcome::Step),
            Command::Next => {
                self.episode += 1;
                self.env
                    .reset(episode_seed(base_seed, world, self.episode))
                    .map(Outcome::Reset)
            }
            Command::Idle => Ok(Outcome::Idle),
        };
        self.outcome = Some(outcome);
    }

    fn step(
        &mut self,
        action: [f32; 2],
        world: usize,
        base_seed: u64,
    ) -> Result<VecStep, EnvError> {
        let step = self.env.step(action)?;
        let pose = self.env.robot_pose().ok_or(EnvError::NotReset)?;
        let reset_observation = if step.terminated || step.truncated {
            self.episode += 1;
            Some(
                self.env
                    .reset(episode_seed(base_seed, world, self.episode))?,
            )
        } else {
            None
        };
        Ok(VecStep {
            step,
            reset_observation,
            pose,
        })
    }
}

/// State shared by the calling thread and the helpers.
///
/// Round `r` (counting from 1) asks every world for one command. Thread `k` of `T` owns a
/// home block of worlds, `k * n / T .. (k + 1) * n / T`, and takes those first, so a world
/// mostly stays in one core's cache; then it helps the others from the far end of their
/// blocks. A thread takes world `w` by moving `claims[w]` from `r - 1` to `r`.
#[derive(Debug)]
struct Shared {
    slots: Vec<Mutex<Slot>>,
    claims: Vec<AtomicU64>,
    base_seed: u64,
    threads: usize,
    round: AtomicU64,
    finished: AtomicUsize,
    parked: AtomicUsize,
    stop: AtomicBool,
    spin: Duration,
}

impl Shared {
    fn slot(&self, world: usize) -> MutexGuard<'_, Slot> {
        // A slot's lock is only ever held for one world's step; a panic there is a bug
        // that `VecEnv::run_round` passes on, so a poisoned lock holds nothing to save.
        self.slots[world]
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// Thread `thread`'s share of round `round`: its home block, then any world still free.
    fn work(&self, thread: usize, round: u64) {
        let n = self.slots.len();
        let home_start = thread * n / self.threads;
        let home_end = (thread + 1) * n / self.threads;
        let others = (1..=n - (home_end - home_start)).map(|j| (home_start + n - j) % n);
        for world in (home_start..home_end).chain(others) {
            let taken = self.claims[world]
                .compare_exchange(round - 1, round, Ordering::AcqRel, Ordering::Relaxed)
                .is_ok();
            if taken {
                self.slot(world).run(world, self.base_seed);
                self.finished.fetch_add(1, Ordering::Release);
            }
        }
    }

    /// Helper `thread`'s life: work each round, spin a while for the next, park, until
    /// told to stop.
    fn helper(&self, thread: usize) {
        let mut seen = 0;
        loop {
            let round = self.round.load(Ordering::SeqCst);
            if round > seen {
                self.work(thread, round);
                seen = round;
                continue;
            }
            if self.stop.load(Ordering::SeqCst) {
                return;
            }
            let idle = Instant::now();
            let mut spins = 0_u32;
            let waiting =
                || self.round.load(Ordering::SeqCst) == seen && !self.stop.load(Ordering::SeqCst);
            while waiting() {
                std::hint::spin_loop();
                spins += 1;
                if spins.is_multiple_of(64) && idle.elapsed() >= self.spin {
                    self.parked.fetch_add(1, Ordering::SeqCst);
                    // Checked again after announcing the park: a round published before
                    // this point is seen here, one published after it unparks us.
                    if waiting() {
                        std::thread::park();
                    }
                    self.parked.fetch_sub(1, Ordering::SeqCst);
                }
            }
        }
    }
}

/// Rounds the calling thread runs alone after one in which it waited for the helpers
/// longer than it worked itself (the helpers are short of cores, taken by other programs);
/// then the helpers are tried again.
const SOLO_ROUNDS: u32 = 64;

/// `N` independent worlds, stepped on a fixed number of threads.
///
/// The results do not depend on the thread count, nor on which thread steps which world.
#[derive(Debug)]
pub struct VecEnv {
    shared: Arc<Shared>,
    helpers: Vec<JoinHandle<()>>,
    /// Rounds still to run on the calling thread alone (see [`SOLO_ROUNDS`]).
    solo_rounds: u32,
}

impl VecEnv {
    /// How long an idle helper thread spins before it parks.
    pub const DEFAULT_SPIN: Duration = Duration::from_micros(200);

    /// `n` worlds over the same source and config, stepped on `threads` threads (the
    /// calling one and `threads - 1` helpers; 0 counts as 1).
    pub fn new(
        config: &EnvConfig,
        source: &EnvSource,
        n: usize,
        base_seed: u64,
        threads: usize,
    ) -> Result<Self, EnvError> {
        Self::with_spin(config, source, n, base_seed, threads, Self::DEFAULT_SPIN)
    }

    /// As [`VecEnv::new`], with idle helpers spinning for `spin` before they park.
    pub fn with_spin(
        config: &EnvConfig,
        source: &EnvSource,
        n: usize,
        base_seed: u64,
        threads: usize,
        spin: Duration,
    ) -> Result<Self, EnvError> {
        let slots = (0..n)
            .map(|_| {
                Ok(Mutex::new(Slot {
                    env: NavEnv::new(config.clone(), source.clone())?,
                    episode: 0,
                    command: Command::Reset,
                    outcome: None,
                }))
            })
            .collect::<Result<_, EnvError>>()?;
        let threads = threads.max(1).min(n.max(1));
        let shared = Arc::new(Shared {
            slots,
            base_seed,
            claims: (0..n).map(|_| AtomicU64::new(0)).collect(),
            threads,
            round: AtomicU64::new(0),
            finished: AtomicUsize::new(0),
            parked: AtomicUsize::new(0),
            stop: AtomicBool::new(false),
            spin,
        });
        let helpers = (1..threads)
            .map(|k| {
                let shared = Arc::clone(&shared);
                std::thread::Builder::new()
                    .name(format!("vec-env-{k}"))
                    .spawn(move || shared.helper(k))
                    .map_err(EnvError::Thread)
            })
            .collect::<Result<_, _>>()?;
        Ok(Self {
            shared,
            helpers,
            solo_rounds: 0,
        })
    }

    /// Number of worlds.
    pub fn len(&self) -> usize {
        self.shared.slots.len()
    }

    /// Whether there are no worlds.
    pub fn is_empty(&self) -> bool {
        self.shared.slots.is_empty()
    }

    /// Threads that step the worlds, the calling one included.
    pub fn threads(&self) -> usize {
        self.helpers.len() + 1
    }

    /// World `world`'s robot pose `(x, y, heading)`; `None` before the first reset or for a
    /// world that does not exist.
    pub fn robot_pose(&self, world: usize) -> Option<[f32; 3]> {
        if world >= self.len() {
            return None;
        }
        self.shared.slot(world).env.robot_pose()
    }

    /// Resets every world to its first episode.
    pub fn reset(&mut self) -> Result<Vec<Observation>, EnvError> {
        self.run_round(|_| Command::Reset)
            .into_iter()
            .map(|outcome| match outcome? {
                Outcome::Reset(observation) => Ok(observation),
                Outcome::Step(_) | Outcome::Idle => {
                    unreachable!("a reset round gives reset outcomes")
                }
            })
            .collect()
    }

    /// Steps world `i` with `actions[i]`; a world whose episode ends is reset at once.
    /// `actions` must have exactly one entry per world.
    pub fn step(&mut self, actions: &[[f32; 2]]) -> Result<Vec<VecStep>, EnvError> {
        self.check_count(actions.len())?;
        self.run_round(|w| Command::Step(actions[w]))
            .into_iter()
            .map(|outcome| match outcome? {
                Outcome::Step(step) => Ok(step),
                Outcome::Reset(_) | Outcome::Idle => {
                    unreachable!("a step round gives step outcomes")
                }
            })
            .collect()
    }

    /// As [`VecEnv::step`], but only the worlds whose action is `Some` take a step; the
    /// others are left as they are and get `None` (for callers that start a finished
    /// world's next episode one call later, as Gymnasium's default autoreset does).
    pub fn step_some(
        &mut self,
        actions: &[Option<[f32; 2]>],
    ) -> Result<Vec<Option<VecStep>>, EnvError> {
        self.check_count(actions.len())?;
        self.run_round(|w| actions[w].map_or(Command::Idle, Command::Step))
            .into_iter()
            .map(|outcome| match outcome? {
                Outcome::Step(step) => Ok(Some(step)),
                Outcome::Idle => Ok(None),
                Outcome::Reset(_) => unreachable!("a step round gives step outcomes"),
            })
            .collect()
    }

    /// Starts the next episode of every world whose `mask` entry is set, wherever its
    /// current one stands (episode `e + 1` of world `i` is `episode_seed(base_seed, i, e + 1)`);
    /// the others are left as they are and get `None`. `mask` must have one entry per world.
    pub fn reset_some(&mut self, mask: &[bool]) -> Result<Vec<Option<Observation>>, EnvError> {
        self.check_count(mask.len())?;
        self.run_round(|w| {
            if mask[w] {
                Command::Next
            } else {
                Command::Idle
            }
        })
        .into_iter()
        .map(|outcome| match outcome? {
            Outcome::Reset(observation) => Ok(Some(observation)),
            Outcome::Idle => Ok(None),
            Outcome::Step(_) => unreachable!("a reset round gives reset outcomes"),
        })
        .collect()
    }

    /// An error unless `given` (actions or mask entries) is one per world.
    fn check_count(&self, given: usize) -> Result<(), EnvError> {
        if given == self.len() {
            Ok(())
        } else {
            Err(EnvError::ActionCount {
                worlds: self.len(),
                actions: given,
            })
        }
    }

    /// Gives every world its command, runs the round on all threads and collects the
    /// outcomes in world order.
    fn run_round(&mut self, command: impl Fn(usize) -> Command) -> Vec<Result<Outcome, EnvError>> {
        let shared = &*self.shared;
        let n = shared.slots.len();
        if self.helpers.is_empty() || self.solo_rounds > 0 {
            // No round is published: the helpers' claims stay as they are.
            self.solo_rounds = self.solo_rounds.saturating_sub(1);
            return (0..n)
                .map(|w| {
                    let mut slot = shared.slot(w);
                    slot.command = command(w);
                    slot.run(w, shared.base_seed);
                    slot.outcome.take().expect("the world ran this round")
                })
                .collect();
        }
        for w in 0..n {
            shared.slot(w).command = command(w);
        }
        let round = shared.round.fetch_add(1, Ordering::SeqCst) + 1;
        if shared.parked.load(Ordering::SeqCst) > 0 {
            self.helpers.iter().for_each(|h| h.thread().unpark());
        }
        let started = Instant::now();
        shared.work(0, round);
        let worked = started.elapsed();
        let end = usize::try_from(round)
            .unwrap_or(usize::MAX)
            .saturating_mul(n);
        while shared.finished.load(Ordering::Acquire) < end {
            if let Some(k) = self.helpers.iter().position(JoinHandle::is_finished) {
                // A helper only returns when told to stop, so it panicked: pass it on.
                let helper = self.helpers.swap_remove(k);
                if let Err(panic) = helper.join() {
                    std::panic::resume_unwind(panic);
                }
            }
            std::hint::spin_loop();
        }
        if started.elapsed() > worked * 2 {
            self.solo_rounds = SOLO_ROUNDS;
        }
        (0..n)
            .map(|w| {
                shared
                    .slot(w)
                    .outcome
                    .take()
                    .expect("every world ran this round")
            })
            .collect()
    }
}

impl Drop for VecEnv {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        for helper in self.helpers.drain(..) {
            helper.thread().unpark();
            // A helper that panicked has already been reported by `run_round`.
            let _ = helper.join();
        }
    }
}
