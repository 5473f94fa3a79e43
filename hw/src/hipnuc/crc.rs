//! CRC-16/XMODEM: polynomial 0x1021, initial value 0, no reflection, no final XOR.

/// Updates `crc` with `bytes`.
///
/// ```
/// use scantwin_hw::hipnuc::crc16_xmodem;
/// assert_eq!(crc16_xmodem(0, b"123456789"), 0x31C3); // the catalogue check value
/// ```
pub fn crc16_xmodem(mut crc: u16, bytes: &[u8]) -> u16 {
    for &b in bytes {
        crc ^= u16::from(b) << 8;
        for _ in 0..8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ 0x1021
            } else {
                crc << 1
            };
        }
    }
    crc
}

/// The CRC of a HiPNUC frame: over its first four bytes (sync and LEN), then the
/// payload; the CRC field itself is left out.
pub fn frame_crc(head: &[u8; 4], payload: &[u8]) -> u16 {
    crc16_xmodem(crc16_xmodem(0, head), payload)
}
