//! The capture's random stream: `rand_chacha`'s `ChaCha8Rng`, word for word, with its block
//! buffer held here so that a robot's draws can look at their words before taking them.
//!
//! `ChaCha8Rng` is `rand_core`'s `BlockRng` over `ChaCha8Core`: 64 `u32` words a refill (four
//! ChaCha8 blocks), read in order, a `u64` from two of them (low word first). [`CaptureStream`]
//! keeps the same core, buffer and reads, so its words are that generator's for any mix of
//! calls (the tests hold it to `ChaCha8Rng` bit for bit). What `BlockRng` cannot give is a look
//! ahead: [`CaptureStream::take_if`] reads the next words where the buffer holds them and takes them
//! only if the caller accepts them. The capture reads a robot's four words so (its dropout
//! draw and three Gaussian ones), tests all three Gaussian draws' common case at once, and
//! takes the four words in one step; where any test fails it leaves the words and draws one
//! after another as before. That is about 25 instructions a robot-sample less than four calls
//! of `BlockRng`'s `next_u64`, each of which tests the buffer and stores its index. Written by
//! hand for that reason only: the generator itself is the library's.

use rand::rand_core::block::Generator;
use rand::{SeedableRng, TryRng};
use rand_chacha::ChaCha8Core;
use std::convert::Infallible;

/// Words of one refill (`ChaCha8Core`'s four blocks of 16).
const WORDS: usize = 64;

/// `ChaCha8Rng`'s stream (see the module's doc).
#[derive(Clone, Debug)]
pub struct CaptureStream {
    core: ChaCha8Core,
    words: [u32; WORDS],
    /// The next word to read; `WORDS` when the buffer is spent (as it starts).
    next: usize,
}

impl CaptureStream {
    /// The stream of `ChaCha8Rng::seed_from_u64(seed)`.
    pub fn seed_from_u64(seed: u64) -> CaptureStream {
        CaptureStream {
            core: ChaCha8Core::seed_from_u64(seed),
            words: [0; WORDS],
            next: WORDS,
        }
    }

    /// The next `K` 64-bit words, given to `accept`, and taken from the stream only if it
    /// returns `Some`; `None` (nothing taken, `accept` not called) where the buffer holds
    /// fewer than `2 K` unread `u32` words. Each word is the one `next_u64` would return.
    #[inline(always)]
    pub fn take_if<const K: usize, T>(
        &mut self,
        accept: impl FnOnce([u64; K]) -> Option<T>,
    ) -> Option<T> {
        let end = self.next.checked_add(2 * K)?;
        let words = self.words.get(self.next..end)?;
        let mut out = [0; K];
        for (o, pair) in out.iter_mut().zip(words.chunks_exact(2)) {
            if let [lo, hi] = *pair {
                *o = (u64::from(hi) << 32) | u64::from(lo);
            }
        }
        let taken = accept(out)?;
        self.next = end;
        Some(taken)
    }

    /// A new buffer from the core, its first word next.
    #[inline(never)] // once every 64 words: kept out of the draws' inlined loop
    fn refill(&mut self) {
        self.core.generate(&mut self.words);
        self.next = 0;
    }

    /// The word at `i` (always within the buffer where it is called).
    #[inline(always)]
    fn word(&self, i: usize) -> u32 {
        self.words.get(i).copied().unwrap_or_default()
    }
}

/// `rng.random::<f64>()` from the word `next_u64` gave it (`rand`'s `StandardUniform`): the
/// word's top 53 bits over 2⁵³, in [0, 1). A test holds it to the library's for the stream's
/// words.
#[inline(always)]
pub fn unit_interval(word: u64) -> f64 {
    const SCALE: f64 = 1.0 / (1_u64 << 53) as f64;
    SCALE * (word >> 11) as f64
}

impl TryRng for CaptureStream {
    type Error = Infallible;

    /// `BlockRng::next_word`.
    #[inline]
    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        if self.next >= WORDS {
            self.refill();
        }
        let w = self.word(self.next);
        self.next += 1;
        Ok(w)
    }

    /// `BlockRng::next_u64_from_u32`: two words, low first; across a refill, the last word of
    /// the old buffer and the first of the new.
    #[inline(always)]
    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        let (lo, hi);
        if self.next < WORDS - 1 {
            (lo, hi) = (self.word(self.next), self.word(self.next + 1));
            self.next += 2;
        } else if self.next == WORDS - 1 {
            lo = self.word(WORDS - 1);
            self.refill();
            hi = self.word(0);
            self.next = 1;
        } else {
            self.refill();
            (lo, hi) = (self.word(0), self.word(1));
            self.next = 2;
        }
        Ok((u64::from(hi) << 32) | u64::from(lo))
    }

    /// `BlockRng::fill_bytes`: whole words as little-endian bytes, the last one cut.
    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        rand::rand_core::utils::fill_bytes_via_next_word(dst, || self.try_next_u32())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use rand::Rng;
    use rand_chacha::ChaCha8Rng;

    /// One read of either stream.
    #[derive(Debug, Clone)]
    enum Read {
        U32,
        U64,
        Bytes(usize),
        /// `take_if` of three words, accepted or not (the reference reads them only if so).
        Take(bool),
    }

    fn read() -> impl Strategy<Value = Read> {
        prop_oneof![
            4 => Just(Read::U64),
            1 => Just(Read::U32),
            1 => (0_usize..80).prop_map(Read::Bytes),
            3 => any::<bool>().prop_map(Read::Take),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        /// Any mix of reads gives `ChaCha8Rng`'s words, and `take_if` the words `next_u64`
        /// gives (where it gives any; where it does not, the buffer held fewer than 6 words).
        #[test]
        fn every_read_is_chacha8rngs(seed in any::<u64>(), reads in proptest::collection::vec(read(), 1..400)) {
            let mut ours = CaptureStream::seed_from_u64(seed);
            let mut theirs = ChaCha8Rng::seed_from_u64(seed);
            for r in reads {
                match r {
                    Read::U32 => prop_assert_eq!(ours.next_u32(), theirs.next_u32()),
                    Read::U64 => prop_assert_eq!(ours.next_u64(), theirs.next_u64()),
                    Read::Bytes(n) => {
                        let (mut a, mut b) = (vec![0; n], vec![0; n]);
                        ours.fill_bytes(&mut a);
                        theirs.fill_bytes(&mut b);
                        prop_assert_eq!(a, b);
                    }
                    Read::Take(accept) => {
                        let room = WORDS.saturating_sub(ours.next);
                        let mut seen = None;
                        let got = ours.take_if(|w: [u64; 3]| {
                            seen = Some(w);
                            accept.then_some(w)
                        });
                        prop_assert_eq!(seen.is_some(), room >= 6);
                        prop_assert_eq!(got.is_some(), accept && room >= 6);
                        if let Some(w) = got {
                            prop_assert_eq!(w, [(); 3].map(|()| theirs.next_u64()));
                        }
                    }
                }
            }
            prop_assert_eq!(ours.next_u64(), theirs.next_u64());
        }
    }

    proptest! {
        /// `unit_interval` of the next word is the library's uniform draw from it.
        #[test]
        fn the_unit_draw_is_rands(seed in any::<u64>(), skip in 0_usize..70) {
            use rand::RngExt;
            let mut ours = CaptureStream::seed_from_u64(seed);
            for _ in 0..skip {
                ours.next_u32();
            }
            let mut theirs = ours.clone();
            for _ in 0..200 {
                let word = ours.next_u64();
                let want: f64 = theirs.random();
                prop_assert_eq!(unit_interval(word).to_bits(), want.to_bits());
            }
        }
    }

    #[test]
    fn a_new_stream_is_seed_from_u64s_first_words() {
        for seed in [0, 1, 7, u64::MAX] {
            let mut ours = CaptureStream::seed_from_u64(seed);
            let mut theirs = ChaCha8Rng::seed_from_u64(seed);
            for _ in 0..200 {
                assert_eq!(ours.next_u64(), theirs.next_u64());
            }
        }
    }
}
