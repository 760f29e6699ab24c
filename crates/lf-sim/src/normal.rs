//! The capture's Gaussian draw: `rand_distr`'s `StandardNormal`, bit for bit and word for word
//! of the stream, with its common case inlined. `rand_distr` samples by the ziggurat (Marsaglia
//! & Tsang 2000): one 64-bit word gives a layer `i` and a value `u` in [−1, 1), and
//! `x = u X[i]` is the draw whenever `|x| < X[i + 1]`, 98.5 % of the time. Its sampler is one
//! function out of line (about 50 instructions a draw with its prologue and the generator's
//! call); inlined here, that test costs about 10. Every other case (a wedge or the tail, which
//! read more words) is handed to `rand_distr` itself with the word already read put back in
//! front of the stream, so the draw, and every word the stream gives after it, is the
//! library's. Written by hand for that reason only: `rand_distr` keeps its table private, so
//! its layers are repeated below, and the tests check every layer against the library.

use rand::{Rng, RngExt, TryRng};
use rand_distr::StandardNormal;
use std::convert::Infallible;

/// A standard normal draw from `rng`: `rng.sample(StandardNormal)`'s value, from the same words.
#[inline(always)]
pub fn standard_normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    let bits = rng.next_u64();
    if let Some(x) = common_case(bits) {
        return x;
    }
    Held {
        word: Some(bits),
        rng,
    }
    .sample(StandardNormal)
}

/// The draw from `bits`, the stream's next word, where it is the ziggurat's common case (its
/// first test passes, 98.5 % of words); `None` where the library reads on.
#[inline(always)]
pub fn common_case(bits: u64) -> Option<f64> {
    // `rand_distr::utils::ziggurat`'s first test, symmetric: the low 8 bits choose the layer,
    // the high 52 the mantissa of a value in [2, 4), less 3.
    let i = (bits & 0xff) as usize;
    let u = f64::from_bits((bits >> 12) | 0x4000_0000_0000_0000) - 3.0;
    let (&xi, &next) = (ZIG_NORM_X.get(i)?, ZIG_NORM_X.get(i + 1)?);
    let x = u * xi;
    (x.abs() < next).then_some(x)
}

/// `word`, then `rng`'s words: the stream as it was before `word` was read from it.
struct Held<'r, R: ?Sized> {
    word: Option<u64>,
    rng: &'r mut R,
}

impl<R: Rng + ?Sized> TryRng for Held<'_, R> {
    type Error = Infallible;

    /// The low half of the next word (the sampler reads whole words; this is for completeness).
    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        Ok(self.try_next_u64()? as u32)
    }

    #[inline]
    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        Ok(self.word.take().unwrap_or_else(|| self.rng.next_u64()))
    }

    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        rand::rand_core::utils::fill_bytes_via_next_word(dst, || self.try_next_u64())
    }
}

/// The layers of `rand_distr` 0.6's normal ziggurat (`ziggurat_tables::ZIG_NORM_X`, generated
/// by its `ziggurat_tables.py`; MIT or Apache-2.0, as this crate): `X[i]` is the right edge of
/// layer `i`, from the tail's `X[0]` down to `X[256] = 0`.
// The digits as the library's generator printed them (18 significant, more than an f64
// holds), so that they parse to the library's doubles.
#[allow(clippy::excessive_precision)]
#[rustfmt::skip]
static ZIG_NORM_X: [f64; 257] =
    [3.910757959537090045, 3.654152885361008796, 3.449278298560964462, 3.320244733839166074,
     3.224575052047029100, 3.147889289517149969, 3.083526132001233044, 3.027837791768635434,
     2.978603279880844834, 2.934366867207854224, 2.894121053612348060, 2.857138730872132548,
     2.822877396825325125, 2.790921174000785765, 2.760944005278822555, 2.732685359042827056,
     2.705933656121858100, 2.680514643284522158, 2.656283037575502437, 2.633116393630324570,
     2.610910518487548515, 2.589575986706995181, 2.569035452680536569, 2.549221550323460761,
     2.530075232158516929, 2.511544441625342294, 2.493583041269680667, 2.476149939669143318,
     2.459208374333311298, 2.442725318198956774, 2.426670984935725972, 2.411018413899685520,
     2.395743119780480601, 2.380822795170626005, 2.366237056715818632, 2.351967227377659952,
     2.337996148795031370, 2.324308018869623016, 2.310888250599850036, 2.297723348901329565,
     2.284800802722946056, 2.272108990226823888, 2.259637095172217780, 2.247375032945807760,
     2.235313384928327984, 2.223443340090905718, 2.211756642882544366, 2.200245546609647995,
     2.188902771624720689, 2.177721467738641614, 2.166695180352645966, 2.155817819875063268,
     2.145083634046203613, 2.134487182844320152, 2.124023315687815661, 2.113687150684933957,
     2.103474055713146829, 2.093379631137050279, 2.083399693996551783, 2.073530263516978778,
     2.063767547809956415, 2.054107931648864849, 2.044547965215732788, 2.035084353727808715,
     2.025713947862032960, 2.016433734904371722, 2.007240830558684852, 1.998132471356564244,
     1.989106007615571325, 1.980158896898598364, 1.971288697931769640, 1.962493064942461896,
     1.953769742382734043, 1.945116560006753925, 1.936531428273758904, 1.928012334050718257,
     1.919557336591228847, 1.911164563769282232, 1.902832208548446369, 1.894558525668710081,
     1.886341828534776388, 1.878180486290977669, 1.870072921069236838, 1.862017605397632281,
     1.854013059758148119, 1.846057850283119750, 1.838150586580728607, 1.830289919680666566,
     1.822474540091783224, 1.814703175964167636, 1.806974591348693426, 1.799287584547580199,
     1.791640986550010028, 1.784033659547276329, 1.776464495522344977, 1.768932414909077933,
     1.761436365316706665, 1.753975320315455111, 1.746548278279492994, 1.739154261283669012,
     1.731792314050707216, 1.724461502945775715, 1.717160915015540690, 1.709889657069006086,
     1.702646854797613907, 1.695431651932238548, 1.688243209434858727, 1.681080704722823338,
     1.673943330923760353, 1.666830296159286684, 1.659740822855789499, 1.652674147080648526,
     1.645629517902360339, 1.638606196773111146, 1.631603456932422036, 1.624620582830568427,
     1.617656869570534228, 1.610711622367333673, 1.603784156023583041, 1.596873794420261339,
     1.589979870021648534, 1.583101723393471438, 1.576238702733332886, 1.569390163412534456,
     1.562555467528439657, 1.555733983466554893, 1.548925085471535512, 1.542128153226347553,
     1.535342571438843118, 1.528567729435024614, 1.521803020758293101, 1.515047842773992404,
     1.508301596278571965, 1.501563685112706548, 1.494833515777718391, 1.488110497054654369,
     1.481394039625375747, 1.474683555695025516, 1.467978458615230908, 1.461278162507407830,
     1.454582081885523293, 1.447889631277669675, 1.441200224845798017, 1.434513276002946425,
     1.427828197027290358, 1.421144398672323117, 1.414461289772464658, 1.407778276843371534,
     1.401094763676202559, 1.394410150925071257, 1.387723835686884621, 1.381035211072741964,
     1.374343665770030531, 1.367648583594317957, 1.360949343030101844, 1.354245316759430606,
     1.347535871177359290, 1.340820365893152122, 1.334098153216083604, 1.327368577624624679,
     1.320630975217730096, 1.313884673146868964, 1.307128989027353860, 1.300363230327433728,
     1.293586693733517645, 1.286798664489786415, 1.279998415710333237, 1.273185207661843732,
     1.266358287014688333, 1.259516886060144225, 1.252660221891297887, 1.245787495544997903,
     1.238897891102027415, 1.231990574742445110, 1.225064693752808020, 1.218119375481726552,
     1.211153726239911244, 1.204166830140560140, 1.197157747875585931, 1.190125515422801650,
     1.183069142678760732, 1.175987612011489825, 1.168879876726833800, 1.161744859441574240,
     1.154581450355851802, 1.147388505416733873, 1.140164844363995789, 1.132909248648336975,
     1.125620459211294389, 1.118297174115062909, 1.110938046009249502, 1.103541679420268151,
     1.096106627847603487, 1.088631390649514197, 1.081114409698889389, 1.073554065787871714,
     1.065948674757506653, 1.058296483326006454, 1.050595664586207123, 1.042844313139370538,
     1.035040439828605274, 1.027181966030751292, 1.019266717460529215, 1.011292417434978441,
     1.003256679539591412, 0.995156999629943084, 0.986990747093846266, 0.978755155288937750,
     0.970447311058864615, 0.962064143217605250, 0.953602409875572654, 0.945058684462571130,
     0.936429340280896860, 0.927710533396234771, 0.918898183643734989, 0.909987953490768997,
     0.900975224455174528, 0.891855070726792376, 0.882622229578910122, 0.873271068082494550,
     0.863795545546826915, 0.854189171001560554, 0.844444954902423661, 0.834555354079518752,
     0.824512208745288633, 0.814306670128064347, 0.803929116982664893, 0.793369058833152785,
     0.782615023299588763, 0.771654424216739354, 0.760473406422083165, 0.749056662009581653,
     0.737387211425838629, 0.725446140901303549, 0.713212285182022732, 0.700661841097584448,
     0.687767892786257717, 0.674499822827436479, 0.660822574234205984, 0.646695714884388928,
     0.632072236375024632, 0.616896989996235545, 0.601104617743940417, 0.584616766093722262,
     0.567338257040473026, 0.549151702313026790, 0.529909720646495108, 0.509423329585933393,
     0.487443966121754335, 0.463634336771763245, 0.437518402186662658, 0.408389134588000746,
     0.375121332850465727, 0.335737519180459465, 0.286174591747260509, 0.215241895913273806,
     0.000000000000000000];

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// `words` first, then `rest`'s stream.
    struct Words {
        words: Vec<u64>,
        rest: ChaCha8Rng,
    }

    impl TryRng for Words {
        type Error = Infallible;
        fn try_next_u32(&mut self) -> Result<u32, Infallible> {
            Ok(self.try_next_u64()? as u32)
        }
        fn try_next_u64(&mut self) -> Result<u64, Infallible> {
            Ok(if self.words.is_empty() {
                self.rest.next_u64()
            } else {
                self.words.remove(0)
            })
        }
        fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
            rand::rand_core::utils::fill_bytes_via_next_word(dst, || self.try_next_u64())
        }
    }

    /// Ours and the library's draw from two copies of one stream: the same bits, and the
    /// streams left at the same word.
    fn same_draw(ours: &mut impl Rng, library: &mut impl Rng, what: &str) {
        let (a, b): (f64, f64) = (standard_normal(ours), library.sample(StandardNormal));
        assert_eq!(a.to_bits(), b.to_bits(), "{what}: {a} vs {b}");
        assert_eq!(
            ours.next_u64(),
            library.next_u64(),
            "{what}: the stream after"
        );
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(16))]
        /// For any seed, 200,000 draws in a row (about 3,000 of them past the first test, some
        /// 50 of those into layer 0's tail) are the library's, and leave its stream where the
        /// library leaves it.
        #[test]
        fn the_draws_are_rand_distrs(seed in proptest::prelude::any::<u64>()) {
            let (mut ours, mut library) = (ChaCha8Rng::seed_from_u64(seed), ChaCha8Rng::seed_from_u64(seed));
            for k in 0..200_000 {
                let (a, b): (f64, f64) = (standard_normal(&mut ours), library.sample(StandardNormal));
                proptest::prop_assert_eq!(a.to_bits(), b.to_bits(), "draw {}: {} vs {}", k, a, b);
            }
            proptest::prop_assert_eq!(ours.next_u64(), library.next_u64());
        }
    }

    /// Every layer at the edges of its first test: for each `i`, the values `u` nearest
    /// `±X[i + 1] / X[i]` (where the test turns), `u = −1`, `0` and the largest below 1, each
    /// drawn from a word the test is given and then a stream: the library's draw and stream.
    #[test]
    fn every_layer_is_the_librarys() {
        // Bits 8 to 11, which the draw does not read, set to 1010.
        let words = |m: u64, i: usize| (m << 12) | 0xa00 | i as u64;
        for i in 0..256 {
            let (xi, next) = (ZIG_NORM_X[i], ZIG_NORM_X[i + 1]);
            let edge = next / xi;
            let mut mantissas = vec![0, 1 << 51, (1 << 52) - 1];
            for u in [edge, -edge] {
                let m = ((u + 1.0) * (1u64 << 51) as f64) as i64;
                mantissas.extend((m - 2..=m + 2).map(|m| m.clamp(0, (1 << 52) - 1) as u64));
            }
            for (k, &m) in mantissas.iter().enumerate() {
                let stream = |seed| Words {
                    words: vec![words(m, i)],
                    rest: ChaCha8Rng::seed_from_u64(seed),
                };
                let seed = (i * 16 + k) as u64;
                same_draw(
                    &mut stream(seed),
                    &mut stream(seed),
                    &format!("layer {i}, mantissa {m:#x}"),
                );
            }
        }
    }
}
