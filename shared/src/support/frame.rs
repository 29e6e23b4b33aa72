//! Length + CRC-32 framing, the one envelope of every byte record babble
//! writes to disk: the learner snapshot (after its header) and each record
//! of the daemon's sample log.
//!
//! Layout: payload length (little-endian, 4 or 8 bytes) · CRC-32 (IEEE) of
//! the payload, u32 LE · payload.

use thiserror::Error;

/// How many bytes the length field takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LenWidth {
    /// u32: log records.
    U32,
    /// u64: snapshots.
    U64,
}

impl LenWidth {
    const fn bytes(self) -> usize {
        match self {
            LenWidth::U32 => 4,
            LenWidth::U64 => 8,
        }
    }

    /// Bytes in front of the payload.
    pub const fn header(self) -> usize {
        self.bytes() + 4
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum FrameError {
    /// The bytes end before the frame does; `need` is the frame's length
    /// (or the header's, when not even that is there).
    #[error("frame is cut short: {got} bytes, the frame needs {need}")]
    Short { got: usize, need: u64 },
    #[error("frame length {len} is above the limit of {max} bytes")]
    TooLong { len: u64, max: u64 },
    #[error("frame checksum mismatch")]
    Checksum,
}

/// Appends `payload` framed to `out`. Panics if a `U32` payload is 4 GiB
/// or more (no record comes near that).
pub fn encode(width: LenWidth, payload: &[u8], out: &mut Vec<u8>) {
    match width {
        LenWidth::U32 => {
            let len = u32::try_from(payload.len()).expect("a frame of less than 4 GiB");
            out.extend_from_slice(&len.to_le_bytes());
        }
        LenWidth::U64 => out.extend_from_slice(&(payload.len() as u64).to_le_bytes()),
    }
    out.extend_from_slice(&crc32fast::hash(payload).to_le_bytes());
    out.extend_from_slice(payload);
}

/// The payload of the frame at the start of `bytes` and the frame's whole
/// length; a payload longer than `max_len` is refused before it is read.
pub fn decode(width: LenWidth, bytes: &[u8], max_len: u64) -> Result<(&[u8], usize), FrameError> {
    let h = width.header();
    if bytes.len() < h {
        return Err(FrameError::Short {
            got: bytes.len(),
            need: h as u64,
        });
    }
    let len = match width {
        LenWidth::U32 => u32::from_le_bytes(bytes[..4].try_into().unwrap()) as u64,
        LenWidth::U64 => u64::from_le_bytes(bytes[..8].try_into().unwrap()),
    };
    if len > max_len {
        return Err(FrameError::TooLong { len, max: max_len });
    }
    let need = h as u64 + len;
    if (bytes.len() as u64) < need {
        return Err(FrameError::Short {
            got: bytes.len(),
            need,
        });
    }
    let crc = u32::from_le_bytes(bytes[h - 4..h].try_into().unwrap());
    let payload = &bytes[h..need as usize];
    if crc32fast::hash(payload) != crc {
        return Err(FrameError::Checksum);
    }
    Ok((payload, need as usize))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn layout_is_length_crc_payload() {
        let mut out = Vec::new();
        encode(LenWidth::U32, b"abc", &mut out);
        assert_eq!(&out[..4], &3u32.to_le_bytes());
        // CRC-32 (IEEE) of "abc" is 0x352441c2.
        assert_eq!(&out[4..8], &0x3524_41c2u32.to_le_bytes());
        assert_eq!(&out[8..], b"abc");
        let mut wide = Vec::new();
        encode(LenWidth::U64, b"abc", &mut wide);
        assert_eq!(&wide[..8], &3u64.to_le_bytes());
        assert_eq!(&wide[12..], b"abc");
    }

    #[test]
    fn too_long_is_refused_before_reading() {
        let mut out = Vec::new();
        encode(LenWidth::U32, &[7; 100], &mut out);
        assert_eq!(
            decode(LenWidth::U32, &out, 99),
            Err(FrameError::TooLong { len: 100, max: 99 })
        );
    }

    proptest! {
        /// Every frame decodes to its payload; every cut is `Short`; every
        /// flipped payload bit is `Checksum`.
        #[test]
        fn round_trip_cuts_and_flips(payload in proptest::collection::vec(any::<u8>(), 0..64),
                                     wide in any::<bool>(), flip in any::<usize>()) {
            let w = if wide { LenWidth::U64 } else { LenWidth::U32 };
            let mut out = Vec::new();
            encode(w, &payload, &mut out);
            out.extend_from_slice(b"next");
            let (p, used) = decode(w, &out, u64::MAX).unwrap();
            prop_assert_eq!(p, &payload[..]);
            prop_assert_eq!(used, w.header() + payload.len());
            for cut in 0..used {
                let short = matches!(decode(w, &out[..cut], u64::MAX), Err(FrameError::Short { .. }));
                prop_assert!(short);
            }
            if !payload.is_empty() {
                let mut bad = out.clone();
                bad[w.header() + flip % payload.len()] ^= 1;
                prop_assert_eq!(decode(w, &bad, u64::MAX), Err(FrameError::Checksum));
            }
        }
    }
}
