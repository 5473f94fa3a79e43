//! A HiPNUC frame's payload: a sequence of tagged items, each in the device's units.
//!
//! ```text
//! 5A A5 | LEN u16 LE | CRC u16 LE | payload (LEN bytes): item, item, …
//! 0x91 IMUSOL, 76 B: tag | status u16 | temperature i8 °C | pressure f32 Pa |
//!      system time u32 ms | acc[3] f32 g | gyr[3] f32 deg/s | mag[3] f32 µT |
//!      roll, pitch, yaw f32 deg | quat[4] f32 (w, x, y, z)
//! legacy (HI219/HI229 firmware): 0x90 id u8 | 0xA0 acc 3×i16 mg |
//!      0xB0 gyro 3×i16 0.1 deg/s | 0xC0 mag 3×i16 0.1 µT |
//!      0xD0 Euler 3×i16: pitch 0.01°, roll 0.01°, yaw 0.1° (that order) |
//!      0xD1 quat 4×f32 (w, x, y, z) | 0xF0 pressure f32 Pa
//! ```
//! The older 0x91 layout (HiPNUC Hi229 manual, sec. 6.3.4.2) has the same size and
//! offsets: tag | id u8 | 2 reserved bytes | pressure f32 | time u32 | … . Decoded with
//! the current layout, its id is the low byte of `status` and the reserved bytes are
//! the high byte of `status` and `temperature_c`; every other field means the same.
//! Frames carry no mark of which layout they use. The two layouts also differ in
//! their Euler convention (see [`super::EulerConvention`]); the quaternion does not.

use super::Error;

/// Largest payload: the HiPNUC driver's 512-byte frame buffer less the 6-byte header.
pub const MAX_PAYLOAD: u16 = 506;

/// Item tag: user id.
pub const TAG_ID: u8 = 0x90;
/// Item tag: acceleration, mg.
pub const TAG_ACC: u8 = 0xA0;
/// Item tag: angular rate, 0.1 deg/s.
pub const TAG_GYRO: u8 = 0xB0;
/// Item tag: magnetic field, 0.1 µT.
pub const TAG_MAG: u8 = 0xC0;
/// Item tag: Euler angles (pitch, roll, yaw).
pub const TAG_EULER: u8 = 0xD0;
/// Item tag: quaternion.
pub const TAG_QUAT: u8 = 0xD1;
/// Item tag: pressure, Pa.
pub const TAG_PRESSURE: u8 = 0xF0;
/// Item tag: IMUSOL, everything in floats.
pub const TAG_IMUSOL: u8 = 0x91;
/// Bytes of an IMUSOL item, tag included.
pub const IMUSOL_LEN: usize = 76;

/// The IMUSOL item (tag 0x91), as on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Imusol {
    /// Status word (older firmware: id in the low byte, high byte reserved).
    pub status: u16,
    /// Temperature, °C (older firmware: reserved).
    pub temperature_c: i8,
    /// Air pressure, Pa.
    pub pressure_pa: f32,
    /// The device's time, ms.
    pub system_time_ms: u32,
    /// Acceleration (specific force), g.
    pub acc_g: [f32; 3],
    /// Angular rate, deg/s.
    pub gyr_dps: [f32; 3],
    /// Magnetic field, µT.
    pub mag_ut: [f32; 3],
    /// Roll, deg.
    pub roll_deg: f32,
    /// Pitch, deg.
    pub pitch_deg: f32,
    /// Yaw, deg.
    pub yaw_deg: f32,
    /// Orientation quaternion (w, x, y, z).
    pub quat_wxyz: [f32; 4],
}

/// One payload item.
#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    /// 0x90: user-defined id.
    Id(u8),
    /// 0xA0: acceleration, mg.
    AccMg([i16; 3]),
    /// 0xB0: angular rate, 0.1 deg/s.
    GyroDeciDps([i16; 3]),
    /// 0xC0: magnetic field, 0.1 µT.
    MagDeciUt([i16; 3]),
    /// 0xD0: Euler angles, in the wire's order.
    Euler {
        /// Pitch, 0.01°.
        pitch_centideg: i16,
        /// Roll, 0.01°.
        roll_centideg: i16,
        /// Yaw, 0.1°.
        yaw_decideg: i16,
    },
    /// 0xD1: quaternion (w, x, y, z).
    Quat([f32; 4]),
    /// 0xF0: air pressure, Pa.
    PressurePa(f32),
    /// 0x91: IMUSOL.
    Imusol(Imusol),
    /// An item this codec does not know; its length is unknown, so it holds the rest of
    /// the payload (after the tag) and is always the last item.
    Unknown {
        /// The tag.
        tag: u8,
        /// The payload bytes after the tag.
        rest: Vec<u8>,
    },
}

/// Bytes a known item takes, tag included.
pub fn item_len(tag: u8) -> Option<usize> {
    Some(match tag {
        TAG_ID => 2,
        TAG_ACC | TAG_GYRO | TAG_MAG | TAG_EULER => 7,
        TAG_QUAT => 17,
        TAG_PRESSURE => 5,
        TAG_IMUSOL => IMUSOL_LEN,
        _ => return None,
    })
}

impl Item {
    /// The item's tag.
    pub fn tag(&self) -> u8 {
        match self {
            Item::Id(_) => TAG_ID,
            Item::AccMg(_) => TAG_ACC,
            Item::GyroDeciDps(_) => TAG_GYRO,
            Item::MagDeciUt(_) => TAG_MAG,
            Item::Euler { .. } => TAG_EULER,
            Item::Quat(_) => TAG_QUAT,
            Item::PressurePa(_) => TAG_PRESSURE,
            Item::Imusol(_) => TAG_IMUSOL,
            Item::Unknown { tag, .. } => *tag,
        }
    }

    /// Bytes on the wire, tag included.
    pub fn wire_len(&self) -> usize {
        match self {
            Item::Unknown { rest, .. } => 1 + rest.len(),
            other => item_len(other.tag()).unwrap_or(1),
        }
    }

    /// Appends the item's bytes.
    pub fn encode(&self, out: &mut Vec<u8>) {
        out.push(self.tag());
        let i16s = |out: &mut Vec<u8>, v: &[i16]| {
            v.iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes()))
        };
        let f32s = |out: &mut Vec<u8>, v: &[f32]| {
            v.iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes()))
        };
        match self {
            Item::Id(id) => out.push(*id),
            Item::AccMg(v) | Item::GyroDeciDps(v) | Item::MagDeciUt(v) => i16s(out, v),
            Item::Euler {
                pitch_centideg,
                roll_centideg,
                yaw_decideg,
            } => i16s(out, &[*pitch_centideg, *roll_centideg, *yaw_decideg]),
            Item::Quat(q) => f32s(out, q),
            Item::PressurePa(p) => f32s(out, &[*p]),
            Item::Imusol(s) => {
                out.extend_from_slice(&s.status.to_le_bytes());
                out.extend_from_slice(&s.temperature_c.to_le_bytes());
                f32s(out, &[s.pressure_pa]);
                out.extend_from_slice(&s.system_time_ms.to_le_bytes());
                f32s(out, &s.acc_g);
                f32s(out, &s.gyr_dps);
                f32s(out, &s.mag_ut);
                f32s(out, &[s.roll_deg, s.pitch_deg, s.yaw_deg]);
                f32s(out, &s.quat_wxyz);
            }
            Item::Unknown { rest, .. } => out.extend_from_slice(rest),
        }
    }
}

/// Little-endian readers over an item's bytes (bounds checked by the caller).
struct Le<'a>(&'a [u8]);

impl Le<'_> {
    fn u16(&self, i: usize) -> u16 {
        u16::from_le_bytes([self.0[i], self.0[i + 1]])
    }
    fn i16(&self, i: usize) -> i16 {
        i16::from_le_bytes([self.0[i], self.0[i + 1]])
    }
    fn u32(&self, i: usize) -> u32 {
        u32::from_le_bytes([self.0[i], self.0[i + 1], self.0[i + 2], self.0[i + 3]])
    }
    fn f32(&self, i: usize) -> f32 {
        f32::from_bits(self.u32(i))
    }
    fn i16x3(&self, i: usize) -> [i16; 3] {
        [self.i16(i), self.i16(i + 2), self.i16(i + 4)]
    }
    fn f32xn<const N: usize>(&self, i: usize) -> [f32; N] {
        std::array::from_fn(|k| self.f32(i + 4 * k))
    }
}

fn parse_item(b: &[u8]) -> Item {
    let r = Le(b);
    match b[0] {
        TAG_ID => Item::Id(b[1]),
        TAG_ACC => Item::AccMg(r.i16x3(1)),
        TAG_GYRO => Item::GyroDeciDps(r.i16x3(1)),
        TAG_MAG => Item::MagDeciUt(r.i16x3(1)),
        TAG_EULER => Item::Euler {
            pitch_centideg: r.i16(1),
            roll_centideg: r.i16(3),
            yaw_decideg: r.i16(5),
        },
        TAG_QUAT => Item::Quat(r.f32xn(1)),
        TAG_PRESSURE => Item::PressurePa(r.f32(1)),
        TAG_IMUSOL => Item::Imusol(Imusol {
            status: r.u16(1),
            temperature_c: b[3] as i8,
            pressure_pa: r.f32(4),
            system_time_ms: r.u32(8),
            acc_g: r.f32xn(12),
            gyr_dps: r.f32xn(24),
            mag_ut: r.f32xn(36),
            roll_deg: r.f32(48),
            pitch_deg: r.f32(52),
            yaw_deg: r.f32(56),
            quat_wxyz: r.f32xn(60),
        }),
        tag => Item::Unknown {
            tag,
            rest: b[1..].to_vec(),
        },
    }
}

/// A frame's payload: its items. Built only through [`Frame::new`] or the decoder, so
/// it encodes to a valid frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    items: Vec<Item>,
}

impl Frame {
    /// A frame of `items`: at least one, at most [`MAX_PAYLOAD`] bytes in all, and an
    /// [`Item::Unknown`] (whose tag must be unknown) only as the last.
    pub fn new(items: Vec<Item>) -> Result<Self, Error> {
        if items.is_empty() {
            return Err(Error::InvalidFrame {
                reason: "a frame needs at least one item",
            });
        }
        let len: usize = items.iter().map(Item::wire_len).sum();
        if len > usize::from(MAX_PAYLOAD) {
            return Err(Error::InvalidFrame {
                reason: "payload longer than 506 bytes",
            });
        }
        for (i, item) in items.iter().enumerate() {
            if let Item::Unknown { tag, .. } = item
                && (i + 1 != items.len() || item_len(*tag).is_some())
            {
                return Err(Error::InvalidFrame {
                    reason: "an unknown item must be last and have an unknown tag",
                });
            }
        }
        Ok(Self { items })
    }

    /// Parses a payload (already CRC-checked).
    pub fn from_payload(payload: &[u8]) -> Result<Self, Error> {
        let mut items = Vec::new();
        let mut ofs = 0;
        while ofs < payload.len() {
            let tag = payload[ofs];
            let len = item_len(tag).unwrap_or(payload.len() - ofs);
            let available = payload.len() - ofs;
            if len > available {
                return Err(Error::TruncatedItem {
                    tag,
                    offset: ofs,
                    needed: len,
                    available,
                });
            }
            items.push(parse_item(&payload[ofs..ofs + len]));
            ofs += len;
        }
        Ok(Self { items })
    }

    /// The items, in wire order.
    pub fn items(&self) -> &[Item] {
        &self.items
    }

    /// Payload bytes.
    pub fn payload_len(&self) -> usize {
        self.items.iter().map(Item::wire_len).sum()
    }

    /// Appends the whole frame: sync, LEN, CRC, payload.
    pub fn encode(&self, out: &mut Vec<u8>) {
        let mut payload = Vec::with_capacity(self.payload_len());
        self.items.iter().for_each(|i| i.encode(&mut payload));
        let len = (payload.len() as u16).to_le_bytes();
        let head = [super::SYNC[0], super::SYNC[1], len[0], len[1]];
        out.extend_from_slice(&head);
        out.extend_from_slice(&super::frame_crc(&head, &payload).to_le_bytes());
        out.extend_from_slice(&payload);
    }

    /// The frame's bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut v = Vec::new();
        self.encode(&mut v);
        v
    }

    /// Every item merged into one reading in protocol units (a later item overrides an
    /// earlier one of the same quantity).
    pub fn reading(&self) -> Reading {
        let mut r = Reading::default();
        let f = |v: [i16; 3], scale: f64| v.map(|x| f64::from(x) * scale);
        for item in &self.items {
            match item {
                Item::Id(id) => r.id = Some(*id),
                Item::AccMg(v) => r.acc_g = Some(f(*v, 1e-3)),
                Item::GyroDeciDps(v) => r.gyr_dps = Some(f(*v, 0.1)),
                Item::MagDeciUt(v) => r.mag_ut = Some(f(*v, 0.1)),
                Item::Euler {
                    pitch_centideg,
                    roll_centideg,
                    yaw_decideg,
                } => {
                    r.euler = Some(EulerDeg {
                        roll_deg: f64::from(*roll_centideg) * 0.01,
                        pitch_deg: f64::from(*pitch_centideg) * 0.01,
                        yaw_deg: f64::from(*yaw_decideg) * 0.1,
                        source: EulerSource::LegacyItem,
                    })
                }
                Item::Quat(q) => r.quat_wxyz = Some(q.map(f64::from)),
                Item::PressurePa(p) => r.pressure_pa = Some(f64::from(*p)),
                Item::Imusol(s) => {
                    r.status = Some(s.status);
                    r.temperature_c = Some(s.temperature_c);
                    r.pressure_pa = Some(f64::from(s.pressure_pa));
                    r.system_time_ms = Some(s.system_time_ms);
                    r.acc_g = Some(s.acc_g.map(f64::from));
                    r.gyr_dps = Some(s.gyr_dps.map(f64::from));
                    r.mag_ut = Some(s.mag_ut.map(f64::from));
                    r.euler = Some(EulerDeg {
                        roll_deg: f64::from(s.roll_deg),
                        pitch_deg: f64::from(s.pitch_deg),
                        yaw_deg: f64::from(s.yaw_deg),
                        source: EulerSource::Imusol,
                    });
                    r.quat_wxyz = Some(s.quat_wxyz.map(f64::from));
                }
                Item::Unknown { .. } => {}
            }
        }
        r
    }
}

/// Where Euler angles came from (their convention differs, see
/// [`super::EulerConvention`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EulerSource {
    /// The 0xD0 item.
    LegacyItem,
    /// The 0x91 item.
    Imusol,
}

/// Euler angles, degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EulerDeg {
    /// Roll, deg.
    pub roll_deg: f64,
    /// Pitch, deg.
    pub pitch_deg: f64,
    /// Yaw, deg.
    pub yaw_deg: f64,
    /// Which item they came from.
    pub source: EulerSource,
}

/// A frame's content in protocol units (g, deg/s, µT, deg, Pa), scaled from the wire's
/// integers where needed; `None` where the frame had no such item.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reading {
    /// User id (0x90).
    pub id: Option<u8>,
    /// IMUSOL status word.
    pub status: Option<u16>,
    /// Temperature, °C.
    pub temperature_c: Option<i8>,
    /// Air pressure, Pa.
    pub pressure_pa: Option<f64>,
    /// The device's time, ms.
    pub system_time_ms: Option<u32>,
    /// Acceleration, g.
    pub acc_g: Option<[f64; 3]>,
    /// Angular rate, deg/s.
    pub gyr_dps: Option<[f64; 3]>,
    /// Magnetic field, µT.
    pub mag_ut: Option<[f64; 3]>,
    /// Euler angles.
    pub euler: Option<EulerDeg>,
    /// Orientation quaternion (w, x, y, z).
    pub quat_wxyz: Option<[f64; 4]>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn items_round_trip_through_a_payload() {
        let frame = Frame::new(vec![
            Item::Id(3),
            Item::AccMg([1, -2, 1000]),
            Item::Euler {
                pitch_centideg: -1,
                roll_centideg: 2,
                yaw_decideg: 3,
            },
            Item::Imusol(Imusol {
                status: 7,
                quat_wxyz: [1.0, 0.0, 0.0, 0.0],
                ..Default::default()
            }),
            Item::Unknown {
                tag: 0x42,
                rest: vec![1, 2, 3],
            },
        ])
        .unwrap();
        let bytes = frame.to_bytes();
        assert_eq!(bytes.len(), 6 + 2 + 7 + 7 + 76 + 4);
        assert_eq!(Frame::from_payload(&bytes[6..]).unwrap(), frame);
    }

    #[test]
    fn invalid_frames_are_refused() {
        assert!(Frame::new(vec![]).is_err());
        let unknown = Item::Unknown {
            tag: 0x42,
            rest: vec![],
        };
        assert!(Frame::new(vec![unknown.clone(), Item::Id(1)]).is_err());
        assert!(
            Frame::new(vec![Item::Unknown {
                tag: TAG_ID,
                rest: vec![1]
            }])
            .is_err()
        );
        assert!(Frame::new(vec![Item::Quat([0.0; 4]); 30]).is_err());
    }

    #[test]
    fn a_truncated_item_is_an_error() {
        assert_eq!(
            Frame::from_payload(&[TAG_ID, 1, TAG_ACC, 0, 0]),
            Err(Error::TruncatedItem {
                tag: TAG_ACC,
                offset: 2,
                needed: 7,
                available: 3
            })
        );
    }
}
