//! The ordered stages over one `World`: run them all, one at a time, or swap a stage's systems.
//!
//! Every stage is a [`SystemSet`] of one [`Schedule`]. A resource names the stage allowed to
//! run, so [`Pipeline::step`] runs exactly one stage and [`Pipeline::run`] runs the rest; each
//! call is timed. Inside a stage, work is data-parallel on the pipeline's own rayon pool, sized
//! by [`Options::threads`](crate::options::Options::threads).
//!
//! After a stage runs, the pipeline checks its contract (written at the top of the stage's
//! module in [`crate::systems`], summed up in `docs/architecture.md`): a system that returned
//! an error or panicked, or output the next stages need that is missing, ends the step with an
//! [`Error::Stage`] naming the stage, before a later stage can trip over it.

use std::cell::RefCell;
use std::time::Instant;

use bevy_ecs::error::{BevyError, ErrorContext, FallbackErrorHandler};
use bevy_ecs::prelude::*;
use bevy_ecs::schedule::{IntoScheduleConfigs, ScheduleCleanupPolicy, ScheduleLabel};
use bevy_ecs::system::ScheduleSystem;

use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::resources::{MeshOutput, QualityOutcome};
use crate::systems;

/// The stages, in the order they run.
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Stage {
    /// Split cells until the size function and the topology rules hold.
    Refine,
    /// Limit level differences between neighbouring cells to one.
    Balance,
    /// Create grid points, snap the close ones onto the boundary, push the others away.
    Adjust,
    /// One minimizer per leaf cell: centre, or a point on the boundary.
    Minimize,
    /// A second minimizer in lopsided boundary cells.
    ExtraMinimizer,
    /// Build the elements around every grid edge.
    Connect,
    /// Move vertices to lift angles the construction left outside the range (optional).
    Quality,
}

impl Stage {
    /// All stages in order.
    pub const ALL: [Stage; 7] = [
        Stage::Refine,
        Stage::Balance,
        Stage::Adjust,
        Stage::Minimize,
        Stage::ExtraMinimizer,
        Stage::Connect,
        Stage::Quality,
    ];

    /// The name used in reports and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Refine => "refine",
            Stage::Balance => "balance",
            Stage::Adjust => "adjust",
            Stage::Minimize => "minimize",
            Stage::ExtraMinimizer => "extra_minimizer",
            Stage::Connect => "connect",
            Stage::Quality => "quality",
        }
    }
}

/// A stage's own systems ([`Pipeline::set_stage`]) and those added after them
/// ([`Pipeline::add_to_stage`]).
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Part {
    Own(Stage),
    Added(Stage),
}

/// The stage allowed to run on the next call of the schedule.
#[derive(Resource, Clone, Copy, Debug)]
struct ActiveStage(Stage);

fn stage_is(stage: Stage) -> impl Fn(Res<ActiveStage>) -> bool + Clone {
    move |active: Res<ActiveStage>| active.0 == stage
}

#[derive(ScheduleLabel, Clone, Debug, PartialEq, Eq, Hash)]
struct MeshingSchedule;

thread_local! {
    /// What the systems of the running stage reported to [`record_error`]. The schedule runs on
    /// one thread (single-threaded executor), so the step reads it on the same thread.
    static STAGE_ERRORS: RefCell<Vec<String>> = const { RefCell::new(Vec::new()) };
}

/// The world's system error handler: keeps errors (and caught panics) for [`Pipeline::step`].
fn record_error(error: BevyError, context: ErrorContext) {
    let message = format!("{} `{}`: {error}", context.kind(), context.name());
    STAGE_ERRORS.with(|errors| errors.borrow_mut().push(message));
}

/// Wall time of one stage run, or of all runs of a stage in [`Pipeline::stage_seconds`].
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct StageTiming {
    /// Written as `"name"` in reports.
    #[serde(rename = "name", serialize_with = "serialize_stage")]
    pub stage: Stage,
    pub seconds: f64,
    /// CPU time of the whole process (every thread) during the stage: on a loaded machine
    /// wall times measure the load, this measures the work.
    pub cpu_seconds: f64,
    /// How many times the stage ran (the repair loop reruns the pipeline).
    pub runs: usize,
    /// The process's peak resident memory so far when the stage ended (0 where the platform
    /// does not tell): the first stage at the final peak is the one that sets it.
    pub peak_bytes: u64,
}

/// Peak resident memory of this process so far (VmHWM), in bytes, or 0.
pub fn peak_resident_bytes() -> u64 {
    let Ok(status) = std::fs::read_to_string("/proc/self/status") else {
        return 0;
    };
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|rest| rest.split_whitespace().next()?.parse::<u64>().ok())
        .map_or(0, |kb| kb * 1024)
}

/// User and system CPU time of this process so far, all threads, in seconds (0 where the
/// platform does not tell).
pub fn process_cpu_seconds() -> f64 {
    #[cfg(unix)]
    {
        // SAFETY: getrusage only writes the struct it is given.
        let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
        if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut usage) } == 0 {
            let seconds = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
            return seconds(usage.ru_utime) + seconds(usage.ru_stime);
        }
    }
    0.0
}

fn serialize_stage<S: serde::Serializer>(stage: &Stage, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(stage.name())
}

/// A world and the schedule that meshes it. Built by [`crate::tri::pipeline`] (2D) or
/// [`crate::tet::pipeline`] (3D).
pub struct Pipeline {
    world: World,
    schedule: Schedule,
    next: usize,
    timings: Vec<StageTiming>,
    threads: rayon::ThreadPool,
}

/// Removes the resources `stage` must write, so that a stage that does not write them fails
/// its contract instead of passing on what an earlier run left.
fn clear_outputs(world: &mut World, stage: Stage) {
    match stage {
        Stage::Connect => {
            world.remove_resource::<MeshOutput<3>>();
            world.remove_resource::<MeshOutput<4>>();
        }
        Stage::Quality => {
            world.remove_resource::<QualityOutcome>();
        }
        _ => {}
    }
}

/// Checks what `stage` must leave for the next stages.
fn check_contract(world: &mut World, stage: Stage) -> Result<(), String> {
    match stage {
        Stage::Refine => systems::refine::contract(world),
        Stage::Balance => systems::balance::contract(world),
        Stage::Adjust => systems::adjust::contract(world),
        Stage::Minimize => systems::minimize::contract(world),
        Stage::ExtraMinimizer => systems::extra_minimizer::contract(world),
        Stage::Connect => systems::connect::contract(world),
        Stage::Quality => systems::quality::contract(world),
    }
}

impl Pipeline {
    /// An empty pipeline over `world` with `threads` workers (0 = all cores); the mesher
    /// modules add their systems with [`Pipeline::set_stage`].
    pub fn new(world: World, threads: usize) -> Result<Pipeline> {
        let threads = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| Error::Options(format!("cannot start {threads} threads: {e}")))?;
        let mut schedule = Schedule::new(MeshingSchedule);
        schedule.set_executor(bevy_ecs::schedule::SingleThreadedExecutor::new());
        for pair in Stage::ALL.windows(2) {
            schedule.configure_sets(pair[0].before(pair[1]));
        }
        for stage in Stage::ALL {
            schedule.configure_sets(stage.run_if(stage_is(stage)));
            schedule.configure_sets(Part::Own(stage).in_set(stage));
            schedule.configure_sets(Part::Added(stage).in_set(stage).after(Part::Own(stage)));
        }
        let mut world = world;
        world.insert_resource(ActiveStage(Stage::Refine));
        world.insert_resource(FallbackErrorHandler(record_error));
        Ok(Pipeline {
            world,
            schedule,
            next: 0,
            timings: Vec::new(),
            threads,
        })
    }

    /// Puts `systems` into `stage`, removing what the stage had (its own systems and added
    /// ones). This is how a caller swaps in their own implementation of a stage; it must keep
    /// the stage's contract (see [`crate::systems`]).
    pub fn set_stage<M>(
        &mut self,
        stage: Stage,
        systems: impl IntoScheduleConfigs<ScheduleSystem, M>,
    ) {
        // Removing from a set that has no systems yet is not an error worth reporting.
        let _ = self.schedule.remove_systems_in_set(
            stage,
            &mut self.world,
            ScheduleCleanupPolicy::RemoveSystemsOnly,
        );
        self.schedule.add_systems(systems.in_set(Part::Own(stage)));
    }

    /// Adds `systems` to `stage`, to run after the stage's own systems (and before the
    /// contract check): to inspect or amend what the stage built.
    pub fn add_to_stage<M>(
        &mut self,
        stage: Stage,
        systems: impl IntoScheduleConfigs<ScheduleSystem, M>,
    ) {
        self.schedule
            .add_systems(systems.in_set(Part::Added(stage)));
    }

    /// Runs the next stage and checks its contract; returns the stage, or `None` when all
    /// stages have run. On an error the stage stays the next one.
    pub fn step(&mut self) -> Result<Option<Stage>> {
        let Some(&stage) = Stage::ALL.get(self.next) else {
            return Ok(None);
        };
        self.world.insert_resource(ActiveStage(stage));
        clear_outputs(&mut self.world, stage);
        let start = Instant::now();
        let cpu_start = process_cpu_seconds();
        let (world, schedule) = (&mut self.world, &mut self.schedule);
        let errors = self.threads.install(|| {
            STAGE_ERRORS.with(|errors| errors.borrow_mut().clear());
            schedule.run(world);
            STAGE_ERRORS.with(|errors| std::mem::take(&mut *errors.borrow_mut()))
        });
        self.timings.push(StageTiming {
            stage,
            seconds: start.elapsed().as_secs_f64(),
            cpu_seconds: process_cpu_seconds() - cpu_start,
            runs: 1,
            peak_bytes: peak_resident_bytes(),
        });
        let failed = |message: String| Error::Stage {
            stage: stage.name(),
            message,
        };
        if !errors.is_empty() {
            return Err(failed(errors.join("; ")));
        }
        check_contract(&mut self.world, stage).map_err(failed)?;
        self.next += 1;
        Ok(Some(stage))
    }

    /// Runs every stage not run yet; stops at the first error.
    pub fn run(&mut self) -> Result<()> {
        while self.step()?.is_some() {}
        Ok(())
    }

    /// The elements the connect (and quality) stage built, before the region filter.
    pub fn mesh<const N: usize>(&self) -> Option<&Mesh<N>> {
        self.world.get_resource::<MeshOutput<N>>().map(|m| &m.0)
    }

    /// Starts again from the first stage on the same world (the stages keep what they built:
    /// refine splits only what is still too coarse).
    pub fn rewind(&mut self) {
        self.next = 0;
    }

    /// The stage that [`Pipeline::step`] runs next.
    pub fn next_stage(&self) -> Option<Stage> {
        Stage::ALL.get(self.next).copied()
    }

    /// The world, to inspect between stages.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The world, to change between stages.
    pub fn world_mut(&mut self) -> &mut World {
        &mut self.world
    }

    /// Wall time of every stage run so far, in order.
    pub fn timings(&self) -> &[StageTiming] {
        &self.timings
    }

    /// Seconds spent in each stage, summed over runs, in stage order.
    pub fn stage_seconds(&self) -> Vec<StageTiming> {
        Stage::ALL
            .iter()
            .map(|&stage| {
                let runs = self.timings.iter().filter(|t| t.stage == stage);
                StageTiming {
                    stage,
                    seconds: runs.clone().map(|t| t.seconds).sum(),
                    cpu_seconds: runs.clone().map(|t| t.cpu_seconds).sum(),
                    runs: runs.clone().count(),
                    peak_bytes: runs.map(|t| t.peak_bytes).max().unwrap_or(0),
                }
            })
            .collect()
    }

    /// Runs `f` on the pipeline's thread pool (for work outside the stages, like checks).
    pub fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        self.threads.install(f)
    }
}
