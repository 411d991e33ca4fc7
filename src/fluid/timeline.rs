//! What each job and packet of the last frame did, and when: the data behind the talk's SPU
//! monitor (one lane per worker, one colour per job).

/// The jobs of a frame, in order: the talk's five, caldera's pressure projection, and the serial
/// effects pass (spawns, events, terrain reactions), which runs only when the frame plan has
/// effects.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Job {
    Collide,
    Gather,
    Pressure,
    Update,
    Effects,
    Compact,
    Grid,
}

impl Job {
    pub const ALL: [Job; 7] =
        [Job::Collide, Job::Gather, Job::Pressure, Job::Update, Job::Effects, Job::Compact, Job::Grid];

    pub fn name(self) -> &'static str {
        match self {
            Job::Collide => "collide",
            Job::Gather => "gather",
            Job::Pressure => "pressure",
            Job::Update => "update",
            Job::Effects => "effects",
            Job::Compact => "compact",
            Job::Grid => "grid",
        }
    }

    pub fn index(self) -> usize {
        self as usize
    }
}

/// One packet: which job, which worker ran it, when (ns since the frame started), how many items
/// (cells, particles) it covered.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PacketRecord {
    pub job: Job,
    pub worker: u16,
    pub start_ns: u64,
    pub end_ns: u64,
    pub items: u32,
}

/// Timings of one frame.
#[derive(Clone, Debug, Default)]
pub struct FrameTiming {
    /// Wall time of each job (all substeps), ms, in [`Job::ALL`] order.
    pub job_ms: [f64; 7],
    /// Wall time of the whole frame, ms.
    pub frame_ms: f64,
    /// Every packet of the frame's last substep.
    pub packets: Vec<PacketRecord>,
}
