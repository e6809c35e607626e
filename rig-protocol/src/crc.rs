//! CRC-32 (IEEE 802.3, the zlib/PNG one): reflected polynomial 0xEDB88320, initial value
//! and final XOR 0xFFFFFFFF; check value 0xCBF43926 for the ASCII bytes "123456789".
//!
//! Kept here rather than taken from `crc32fast` (which would meet this crate's rule of
//! no I/O, clocks or allocation), on purpose: a datagram is at most a few hundred
//! bytes, where crc32fast's SIMD path gains nothing measurable over this table (one
//! lookup a byte, about 0.2 µs for the largest datagram); this file is the protocol's
//! definition next to docs/rig-protocol.md, line for line the C rig's `rig_crc32`
//! (plant-sim/rig-c/rig_core.c), so the two sides are read and checked side by side;
//! and the rig side builds with no dependency beyond `thiserror`. The tests check it
//! against crc32fast (a dev-dependency) on random inputs, so the two cannot drift.

/// The byte-wise lookup table, built at compile time.
const TABLE: [u32; 256] = {
    let mut table = [0u32; 256];
    let mut n = 0;
    while n < 256 {
        let mut c = n as u32;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
            k += 1;
        }
        table[n] = c;
        n += 1;
    }
    table
};

/// The CRC-32 of `bytes`.
pub fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in bytes {
        c = TABLE[((c ^ b as u32) & 0xFF) as usize] ^ (c >> 8);
    }
    c ^ 0xFFFF_FFFF
}

#[cfg(test)]
mod tests {
    use super::crc32;
    use proptest::prelude::*;

    #[test]
    fn check_value_of_the_standard() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
    }

    proptest! {
        #[test]
        fn equals_crc32fast_on_any_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..2048)) {
            prop_assert_eq!(crc32(&bytes), crc32fast::hash(&bytes));
        }
    }
}
