//! FNV-1a (64 bit), the one hash of the workspace: a bed's fingerprint, the determinism tests'
//! state hash, and (through `pidlab_scene::fnv`) the ids of scenes and stored tasks. Not a
//! cryptographic hash: it names inputs, it does not defend against forged ones.

/// The FNV-1a offset basis.
pub const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// FNV-1a of `bytes`, continuing from `h` ([`FNV_OFFSET`] to start).
pub fn fnv1a(mut h: u64, bytes: &[u8]) -> u64 {
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

#[cfg(test)]
mod tests {
    /// The published FNV-1a 64-bit test vectors ("" and "a", "foobar").
    #[test]
    fn reference_vectors() {
        use super::*;
        assert_eq!(fnv1a(FNV_OFFSET, b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a(FNV_OFFSET, b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a(FNV_OFFSET, b"foobar"), 0x8594_4171_f739_67e8);
    }
}
