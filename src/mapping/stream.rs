//! One pass over a recording through a [`Mapper`], with a progress bar, and what the
//! pass keeps of the cloud for its density.

use std::fs::File;
use std::io::{BufReader, Read};
use std::path::Path;

use anyhow::Context;
use indicatif::ProgressBar;
use scantwin_core::assemble::{CloudPoint, Mapper};
use scantwin_core::frames::PlanarPose;
use scantwin_core::recording::RecordingReader;
use scantwin_core::sensor::Message;

use crate::cloud_out::CloudWriter;
use crate::progress;

/// What one pass over a recording saw.
pub(crate) struct StreamCounts {
    pub scans: u64,
    pub imus: u64,
    pub truncated: bool,
}

/// Pushes every message of `recording` through `mapper` (points to `sink`), with a
/// progress bar; the caller finishes the mapper.
pub(crate) fn stream(
    recording: &Path,
    mapper: &mut Mapper,
    sink: &mut impl FnMut(CloudPoint),
    label: &'static str,
) -> anyhow::Result<StreamCounts> {
    let file_len = std::fs::metadata(recording).map(|m| m.len()).unwrap_or(0);
    let bar = progress::bytes_bar(file_len, label);
    let file =
        File::open(recording).with_context(|| format!("{}: cannot open", recording.display()))?;
    let counting = CountingRead {
        inner: file,
        bar: bar.clone(),
    };
    let mut reader = RecordingReader::new(BufReader::with_capacity(1 << 16, counting), recording)?;
    let (mut scans, mut imus) = (0_u64, 0_u64);
    for message in &mut reader {
        let message = message?;
        match &message {
            Message::Scan(_) => scans += 1,
            Message::Imu(_) => imus += 1,
            _ => {}
        }
        mapper.push(message, sink);
    }
    bar.finish_and_clear();
    Ok(StreamCounts {
        scans,
        imus,
        truncated: reader.truncated(),
    })
}

/// An even subsample of a stream of unknown length, at most `capacity` items: every
/// `stride`-th item is kept, and when the buffer would overflow every other kept item
/// is dropped and the stride doubles. Up to `capacity` items it holds them all; memory
/// stays bounded however long the recording (an hour is 18 M points).
pub(super) struct EvenSample<T> {
    capacity: usize,
    stride: usize,
    seen: usize,
    /// The next multiple of `stride` to keep (no division per point).
    next_kept: usize,
    pub points: Vec<T>,
}

impl<T> EvenSample<T> {
    pub fn new(capacity: usize) -> Self {
        Self {
            capacity: capacity.max(1),
            stride: 1,
            seen: 0,
            next_kept: 0,
            // Reserved, not touched: pages become resident as points arrive, and the
            // buffer is never reallocated (copied) on its way to `capacity`.
            points: Vec::with_capacity(capacity.max(1)),
        }
    }

    pub fn push(&mut self, point: T) {
        if self.seen == self.next_kept {
            if self.points.len() == self.capacity {
                let mut index = 0;
                self.points.retain(|_| {
                    index += 1;
                    index % 2 == 1
                });
                self.stride *= 2;
                if !self.seen.is_multiple_of(self.stride) {
                    self.next_kept += self.stride / 2;
                }
            }
            if self.seen == self.next_kept {
                self.points.push(point);
                self.next_kept += self.stride;
            }
        }
        self.seen += 1;
    }
}

pub(super) fn emit(
    cloud: &mut CloudWriter,
    positions: &mut EvenSample<[f64; 3]>,
    point: &CloudPoint,
    error: &mut Option<anyhow::Error>,
) {
    if error.is_some() {
        return;
    }
    if let Err(err) = cloud.push_point(point) {
        *error = Some(err);
        return;
    }
    positions.push(point.position_m);
}

/// The first `/truth/pose` of a recording, as a planar pose: the map frame is anchored
/// there so clouds and trajectories compare with the scene's truth. Only the frame's
/// origin comes from it; the estimator never sees truth. `None` for real recordings,
/// whose map frame starts at the origin.
pub fn first_true_pose(recording: &Path) -> anyhow::Result<Option<PlanarPose>> {
    let reader = RecordingReader::open(recording)?;
    if reader.truth().is_none() {
        return Ok(None);
    }
    for message in reader {
        if let Ok(Message::TruthPose(truth)) = message {
            // Position, height and heading; roll and pitch are the IMU's to give.
            let start = PlanarPose::from_isometry(&truth.world_from_base);
            return Ok(Some(PlanarPose {
                roll_rad: 0.0,
                pitch_rad: 0.0,
                ..start
            }));
        }
    }
    Ok(None)
}

/// Counts the bytes read into the progress bar.
struct CountingRead {
    inner: File,
    bar: ProgressBar,
}

impl Read for CountingRead {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.bar.inc(n as u64);
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::EvenSample;

    /// The sample is every `stride`-th point of the stream, the same as a stride
    /// subsample of the whole, and never more than its capacity.
    #[test]
    fn even_sample_is_a_stride_subsample_within_capacity() {
        for (count, capacity) in [(10, 16), (16, 16), (17, 16), (1000, 16), (12345, 100)] {
            let mut sample = EvenSample::new(capacity);
            for i in 0..count {
                sample.push([i as f64, 0.0, 0.0]);
            }
            assert!(sample.points.len() <= capacity, "{count}/{capacity}");
            let stride = sample.stride;
            let expected: Vec<f64> = (0..count).step_by(stride).map(|i| i as f64).collect();
            let got: Vec<f64> = sample.points.iter().map(|p| p[0]).collect();
            assert_eq!(got, expected, "{count}/{capacity}");
            if count <= capacity {
                assert_eq!(stride, 1);
            }
        }
    }
}
