//! One scan packet (`AA 55` …): layout, checksum, encoding and sample geometry.
//!
//! ```text
//! byte  0  1 | 2  | 3   | 4   5 | 6   7 | 8  9 | 10 …
//!       AA 55| CT | LSN | FSA   | LSA   | CS   | LSN samples (2 or 3 bytes each)
//! ```
//! All fields little-endian. `CT` bit 0 marks the first packet of a revolution (the
//! "zero" packet). FSA and LSA carry the first and last sample angles as
//! `(angle_deg · 64) << 1 | 1`; bit 0 is a check bit that must be 1. `CS` is the XOR of
//! the 16-bit words PH (`0x55AA`), `LSN << 8 | CT`, FSA, LSA and every sample word; with
//! the 3-byte intensity layout each sample adds two words: the intensity byte as a word
//! and the two distance bytes (YDLidar-SDK `calcCheckSum`).

use super::Error;

/// The packet header, `AA 55` on the wire.
pub const PACKET_HEADER: [u8; 2] = [0xAA, 0x55];
/// Bytes before the samples.
pub const PACKET_HEADER_LEN: usize = 10;
/// Most samples a packet may carry (LSN).
pub const MAX_SAMPLES: u8 = 80;

/// How a packet lays out its samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum SampleLayout {
    /// Two bytes a sample, the distance in ¼ mm, no intensity (X4, G4, …).
    #[default]
    Plain,
    /// Three bytes a sample (T-mini Pro and other intensity models): intensity `u8`, then
    /// a `u16` whose low two bits are interference flags and the rest the distance
    /// (`raw >> 2` mm).
    Intensity8,
}

impl SampleLayout {
    /// Bytes a sample takes on the wire.
    pub fn sample_len(self) -> usize {
        match self {
            SampleLayout::Plain => 2,
            SampleLayout::Intensity8 => 3,
        }
    }

    /// The wire length of a packet with `lsn` samples.
    pub fn packet_len(self, lsn: usize) -> usize {
        PACKET_HEADER_LEN + lsn * self.sample_len()
    }
}

/// One sample as it is on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct RawSample {
    /// The distance word: ¼ mm ([`SampleLayout::Plain`]), or flags in bits 0–1 and
    /// mm in bits 2–15 ([`SampleLayout::Intensity8`]). 0 means no return.
    pub distance: u16,
    /// Intensity (device units); always 0 with [`SampleLayout::Plain`].
    pub intensity: u8,
}

impl RawSample {
    /// A sample of the plain layout from a range in mm (rounded to ¼ mm, saturating).
    pub fn plain_from_mm(range_mm: f64) -> Self {
        Self {
            distance: (range_mm * 4.0).round().clamp(0.0, f64::from(u16::MAX)) as u16,
            intensity: 0,
        }
    }
}

/// How the sample angle is corrected for the triangulation geometry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum AngleCorrection {
    /// The X4's (and other triangulation models') correction,
    /// [`triangulation_correction_deg`].
    #[default]
    Triangulation,
    /// None (T-mini, R3 and TOF models: the SDK skips the correction for them).
    None,
}

impl AngleCorrection {
    /// The correction to add to a sample's angle, degrees.
    pub fn correction_deg(self, range_mm: f64) -> f64 {
        match self {
            AngleCorrection::Triangulation => triangulation_correction_deg(range_mm),
            AngleCorrection::None => 0.0,
        }
    }
}

/// The X4's angle correction for a range `d` in mm:
/// `atan(21.8 · (155.3 − d) / (155.3 · d))` in degrees, 0 for `d = 0` (no return).
///
/// ```
/// use scantwin_hw::x4::triangulation_correction_deg;
/// assert_eq!(triangulation_correction_deg(155.3), 0.0);
/// assert_eq!(triangulation_correction_deg(0.0), 0.0);
/// // Far away it tends to atan(−21.8 / 155.3) ≈ −7.99°.
/// assert!((triangulation_correction_deg(1e9) + 7.9906).abs() < 1e-3);
/// ```
pub fn triangulation_correction_deg(range_mm: f64) -> f64 {
    scantwin_core::sensor::triangulation_correction_rad(range_mm).to_degrees()
}

/// The FSA/LSA word for an angle in degrees (wrapped into [0°, 360°), rounded to 1/64°,
/// check bit set).
///
/// ```
/// use scantwin_hw::x4::{angle_from_raw, angle_to_raw};
/// assert_eq!(angle_to_raw(90.0), (90 * 64) << 1 | 1);
/// assert_eq!(angle_from_raw(angle_to_raw(-0.5)), 359.5);
/// ```
pub fn angle_to_raw(angle_deg: f64) -> u16 {
    let q = (angle_deg.rem_euclid(360.0) * 64.0).round() as u32 % (360 * 64);
    ((q << 1) | 1) as u16
}

/// The angle in degrees of an FSA/LSA word: `(raw >> 1) / 64`.
pub fn angle_from_raw(raw: u16) -> f64 {
    f64::from(raw >> 1) / 64.0
}

/// One scan packet. Built only through [`ScanPacket::new`] or the decoder, so its
/// sample count is in `1..=80` and its angle words have their check bits set.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct ScanPacket {
    ct: u8,
    fsa: u16,
    lsa: u16,
    layout: SampleLayout,
    samples: Vec<RawSample>,
}

impl ScanPacket {
    /// A packet from its raw fields. `fsa` and `lsa` are the raw angle words (see
    /// [`angle_to_raw`]); intensities are zeroed for the plain layout.
    pub fn new(
        ct: u8,
        fsa: u16,
        lsa: u16,
        layout: SampleLayout,
        mut samples: Vec<RawSample>,
    ) -> Result<Self, Error> {
        if samples.is_empty() || samples.len() > usize::from(MAX_SAMPLES) {
            return Err(Error::InvalidPacket {
                reason: "sample count must be 1..=80",
            });
        }
        if fsa & 1 == 0 || lsa & 1 == 0 {
            return Err(Error::InvalidPacket {
                reason: "FSA and LSA need their check bit (bit 0) set",
            });
        }
        if layout == SampleLayout::Plain {
            samples.iter_mut().for_each(|s| s.intensity = 0);
        }
        Ok(Self {
            ct,
            fsa,
            lsa,
            layout,
            samples,
        })
    }

    /// The CT byte.
    pub fn ct(&self) -> u8 {
        self.ct
    }

    /// Whether this is the first packet of a revolution (CT bit 0).
    pub fn is_ring_start(&self) -> bool {
        self.ct & 1 == 1
    }

    /// The raw FSA word.
    pub fn fsa(&self) -> u16 {
        self.fsa
    }

    /// The raw LSA word.
    pub fn lsa(&self) -> u16 {
        self.lsa
    }

    /// The sample layout.
    pub fn layout(&self) -> SampleLayout {
        self.layout
    }

    /// The samples.
    pub fn samples(&self) -> &[RawSample] {
        &self.samples
    }

    /// Number of samples (LSN).
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Never true: a packet has at least one sample.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Bytes on the wire.
    pub fn wire_len(&self) -> usize {
        self.layout.packet_len(self.samples.len())
    }

    /// Angle of the first sample, degrees, uncorrected.
    pub fn first_angle_deg(&self) -> f64 {
        angle_from_raw(self.fsa)
    }

    /// Angle of the last sample, degrees, uncorrected.
    pub fn last_angle_deg(&self) -> f64 {
        angle_from_raw(self.lsa)
    }

    /// Angle between samples: `(LSA − FSA) / (LSN − 1)`, the span taken in (−180°, 180°]
    /// (a packet spans about 24°: LSA a little below FSA is a head that barely moved and
    /// a jittering angle, as in a motor's spin-up, not a turn of 359°, which the SDK's
    /// `+ 360°` would make of it); 0 for a single sample.
    pub fn step_deg(&self) -> f64 {
        let n = self.samples.len();
        if n < 2 {
            return 0.0;
        }
        let mut span = (self.last_angle_deg() - self.first_angle_deg()).rem_euclid(360.0);
        if span > 180.0 {
            span -= 360.0;
        }
        span / (n - 1) as f64
    }

    /// Whether the packet's angles go backwards (LSA behind FSA).
    pub fn goes_backwards(&self) -> bool {
        self.step_deg() < 0.0
    }

    /// Angle of sample `i`, degrees, uncorrected, not wrapped (may pass 360°).
    pub fn sample_sweep_deg(&self, i: usize) -> f64 {
        self.first_angle_deg() + self.step_deg() * i as f64
    }

    /// Range of sample `i`, mm (0 for no return).
    pub fn range_mm(&self, i: usize) -> f64 {
        let d = self.samples[i].distance;
        match self.layout {
            SampleLayout::Plain => f64::from(d) / 4.0,
            SampleLayout::Intensity8 => f64::from(d >> 2),
        }
    }

    /// Interference flags of sample `i` (bits 0–1 of the distance word in the intensity
    /// layout: 2 specular reflection, 3 ambient light); 0 in the plain layout.
    pub fn flags(&self, i: usize) -> u8 {
        match self.layout {
            SampleLayout::Plain => 0,
            SampleLayout::Intensity8 => (self.samples[i].distance & 3) as u8,
        }
    }

    /// Corrected angle of sample `i`, degrees in [0°, 360°).
    pub fn sample_angle_deg(&self, i: usize, correction: AngleCorrection) -> f64 {
        (self.sample_sweep_deg(i) + correction.correction_deg(self.range_mm(i))).rem_euclid(360.0)
    }

    /// The checksum over this packet's words.
    pub fn checksum(&self) -> u16 {
        let lsn = self.samples.len() as u8;
        let mut cs = u16::from_le_bytes(PACKET_HEADER)
            ^ (u16::from(lsn) << 8 | u16::from(self.ct))
            ^ self.fsa
            ^ self.lsa;
        for s in &self.samples {
            if self.layout == SampleLayout::Intensity8 {
                cs ^= u16::from(s.intensity);
            }
            cs ^= s.distance;
        }
        cs
    }

    /// Appends the packet's bytes.
    pub fn encode(&self, out: &mut Vec<u8>) {
        out.reserve(self.wire_len());
        out.extend_from_slice(&PACKET_HEADER);
        out.push(self.ct);
        out.push(self.samples.len() as u8);
        out.extend_from_slice(&self.fsa.to_le_bytes());
        out.extend_from_slice(&self.lsa.to_le_bytes());
        out.extend_from_slice(&self.checksum().to_le_bytes());
        for s in &self.samples {
            if self.layout == SampleLayout::Intensity8 {
                out.push(s.intensity);
            }
            out.extend_from_slice(&s.distance.to_le_bytes());
        }
    }

    /// The packet's bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut v = Vec::new();
        self.encode(&mut v);
        v
    }
}

/// The XOR checksum of a whole packet on the wire (header and samples; the CS field at
/// bytes 8–9 is left out). `bytes` must hold the full packet.
pub(crate) fn wire_checksum(bytes: &[u8], layout: SampleLayout) -> u16 {
    let word = |i: usize| u16::from_le_bytes([bytes[i], bytes[i + 1]]);
    let mut cs = word(0) ^ word(2) ^ word(4) ^ word(6);
    let lsn = usize::from(bytes[3]);
    let mut i = PACKET_HEADER_LEN;
    for _ in 0..lsn {
        if layout == SampleLayout::Intensity8 {
            cs ^= u16::from(bytes[i]);
            i += 1;
        }
        cs ^= word(i);
        i += 2;
    }
    cs
}

/// Builds a packet from wire bytes already checked (length, check bits, checksum).
pub(crate) fn packet_from_wire(bytes: &[u8], layout: SampleLayout) -> ScanPacket {
    let word = |i: usize| u16::from_le_bytes([bytes[i], bytes[i + 1]]);
    let lsn = usize::from(bytes[3]);
    let step = layout.sample_len();
    let samples = (0..lsn)
        .map(|k| {
            let i = PACKET_HEADER_LEN + k * step;
            match layout {
                SampleLayout::Plain => RawSample {
                    distance: word(i),
                    intensity: 0,
                },
                SampleLayout::Intensity8 => RawSample {
                    distance: word(i + 1),
                    intensity: bytes[i],
                },
            }
        })
        .collect();
    ScanPacket {
        ct: bytes[2],
        fsa: word(4),
        lsa: word(6),
        layout,
        samples,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checksum_matches_the_wire_checksum_and_the_cs_field() {
        let samples = (0..5)
            .map(|k| RawSample {
                distance: 1000 + 37 * k,
                intensity: 0,
            })
            .collect();
        let p = ScanPacket::new(
            0,
            angle_to_raw(10.0),
            angle_to_raw(12.0),
            SampleLayout::Plain,
            samples,
        )
        .unwrap();
        let bytes = p.to_bytes();
        assert_eq!(bytes.len(), 20);
        assert_eq!(wire_checksum(&bytes, SampleLayout::Plain), p.checksum());
        assert_eq!(u16::from_le_bytes([bytes[8], bytes[9]]), p.checksum());
        assert_eq!(packet_from_wire(&bytes, SampleLayout::Plain), p);
    }

    #[test]
    fn angles_step_and_wrap() {
        let p = ScanPacket::new(
            0,
            angle_to_raw(359.0),
            angle_to_raw(1.0),
            SampleLayout::Plain,
            vec![RawSample::plain_from_mm(155.3); 3],
        )
        .unwrap();
        assert_eq!(p.step_deg(), 1.0);
        assert_eq!(p.sample_angle_deg(2, AngleCorrection::None), 1.0);
        assert_eq!(p.sample_angle_deg(1, AngleCorrection::None), 0.0);
        // 155.25 mm (the ¼-mm step below 155.3): a correction of +0.0026°.
        let a = p.sample_angle_deg(2, AngleCorrection::Triangulation);
        assert!((a - 1.0026).abs() < 1e-4, "{a}");
    }

    #[test]
    fn correction_at_a_known_range() {
        // d = 1000 mm: atan(21.8 · −844.7 / 155300) = atan(−0.118573) = −6.7622°.
        let c = triangulation_correction_deg(1000.0);
        assert!((c + 6.7622).abs() < 1e-4, "{c}");
    }

    #[test]
    fn invalid_packets_are_refused() {
        let one = vec![RawSample::default()];
        assert!(ScanPacket::new(0, 2, 1, SampleLayout::Plain, one.clone()).is_err());
        assert!(ScanPacket::new(0, 1, 1, SampleLayout::Plain, vec![]).is_err());
        assert!(ScanPacket::new(0, 1, 1, SampleLayout::Plain, vec![one[0]; 81]).is_err());
    }
}
