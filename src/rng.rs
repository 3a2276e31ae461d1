//! Named random streams.
//!
//! Every random number of a run comes from a generator seeded by
//! [`derive_seed`]`(root, purpose, index)`: the study's root seed, what the
//! numbers are for, and which episode (or rollout, or repetition) they serve.
//! A result therefore depends only on those three, never on thread count or
//! scheduling.

use rand::SeedableRng;

/// The generator used everywhere: small, fast, and good enough for Monte Carlo.
pub type SimRng = rand_pcg::Pcg64Mcg;

/// A generator for one derived seed.
pub fn seeded(seed: u64) -> SimRng {
    SimRng::seed_from_u64(seed)
}

/// A seed for stream `purpose`, item `index`, of the study seeded `root`.
pub fn derive_seed(root: u64, purpose: &str, index: u64) -> u64 {
    let mut hash = 0xcbf2_9ce4_8422_2325u64;
    for byte in purpose.bytes() {
        hash = (hash ^ u64::from(byte)).wrapping_mul(0x0100_0000_01b3);
    }
    splitmix(splitmix(root ^ hash).wrapping_add(index))
}

/// One round of SplitMix64: decorrelates nearby inputs.
fn splitmix(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_differ_by_purpose_and_index() {
        let a = derive_seed(1, "evaluate", 0);
        assert_eq!(a, derive_seed(1, "evaluate", 0));
        assert_ne!(a, derive_seed(1, "evaluate", 1));
        assert_ne!(a, derive_seed(1, "train", 0));
        assert_ne!(a, derive_seed(2, "evaluate", 0));
    }
}
