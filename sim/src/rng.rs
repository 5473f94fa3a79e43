//! Every random draw comes from the scenario seed: one ChaCha8 stream per source, so
//! switching one noise source off never shifts another's draws.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The independent random streams of a simulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Stream {
    /// Lidar range noise.
    LidarRange = 1,
    /// Lidar dropout.
    LidarDropout = 2,
    /// IMU white noise.
    Imu = 3,
    /// IMU biases (per run) and their random walk.
    ImuBias = 4,
    /// The encoders' per-run scale errors.
    EncoderScale = 5,
    /// Random wheel-slip bursts.
    SlipEvents = 6,
    /// A device-sampled lidar's head rate and missed ring starts.
    LidarHead = 7,
    /// A device-sampled lidar's zero runs and edges.
    LidarReturns = 8,
}

/// The generator of one stream for this seed.
pub(crate) fn stream(seed: u64, which: Stream) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(which as u64);
    rng
}
