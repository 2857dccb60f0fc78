//! The ordered stages over one `World`: run them all, one at a time, or swap a stage's systems.
//!
//! Every stage is a [`SystemSet`] of one [`Schedule`]. A resource names the stage allowed to
//! run, so [`Pipeline::step`] runs exactly one stage and [`Pipeline::run`] runs the rest; each
//! call is timed. Inside a stage, work is data-parallel on the pipeline's own rayon pool, sized
//! by [`Options::threads`](crate::options::Options::threads).

use std::time::Instant;

use bevy_ecs::prelude::*;
use bevy_ecs::schedule::{IntoScheduleConfigs, ScheduleCleanupPolicy, ScheduleLabel};
use bevy_ecs::system::ScheduleSystem;

use crate::error::{Error, Result};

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

/// The stage allowed to run on the next call of the schedule.
#[derive(Resource, Clone, Copy, Debug)]
struct ActiveStage(Stage);

fn stage_is(stage: Stage) -> impl Fn(Res<ActiveStage>) -> bool + Clone {
    move |active: Res<ActiveStage>| active.0 == stage
}

#[derive(ScheduleLabel, Clone, Debug, PartialEq, Eq, Hash)]
struct MeshingSchedule;

/// Wall time of one stage run.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct StageTiming {
    /// Written as `"name"` in reports.
    #[serde(rename = "name", serialize_with = "serialize_stage")]
    pub stage: Stage,
    pub seconds: f64,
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
        }
        let mut world = world;
        world.insert_resource(ActiveStage(Stage::Refine));
        Ok(Pipeline {
            world,
            schedule,
            next: 0,
            timings: Vec::new(),
            threads,
        })
    }

    /// Puts `systems` into `stage`, removing what the stage had. This is how a caller swaps in
    /// their own implementation of a stage.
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
        self.schedule.add_systems(systems.in_set(stage));
    }

    /// Runs the next stage; returns it, or `None` when all stages have run.
    pub fn step(&mut self) -> Option<Stage> {
        let stage = *Stage::ALL.get(self.next)?;
        self.world.insert_resource(ActiveStage(stage));
        let start = Instant::now();
        let (world, schedule) = (&mut self.world, &mut self.schedule);
        self.threads.install(|| schedule.run(world));
        self.timings.push(StageTiming {
            stage,
            seconds: start.elapsed().as_secs_f64(),
        });
        self.next += 1;
        Some(stage)
    }

    /// Runs every stage not run yet.
    pub fn run(&mut self) {
        while self.step().is_some() {}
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
            .map(|&stage| StageTiming {
                stage,
                seconds: self
                    .timings
                    .iter()
                    .filter(|t| t.stage == stage)
                    .map(|t| t.seconds)
                    .sum(),
            })
            .collect()
    }

    /// Runs `f` on the pipeline's thread pool (for work outside the stages, like checks).
    pub fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        self.threads.install(f)
    }
}
