//! The contact-length filter (docs/model.md §9.1): the surface met averaged over the
//! geometric contact length l_c = √(a·d_s).
//!
//! The mean is taken two ways. Over a window of several steps it is the difference
//! of two reads of the surface's running integral, exact for any wave the samples
//! hold (the analysis's transfer F(s) = (e^{sT} − 1)/(sT) assumes exactly that mean);
//! a quadrature over the window would need points on every wave in it. Over a window
//! of a step or two, as where the workpiece's end shortens it, the two reads'
//! interpolation errors, divided by the short window, would grow without bound, while
//! a quadrature of the surface itself is exact there: no wave the samples hold turns
//! much within two steps.

/// The time the feed takes to carry the workpiece over the geometric contact length
/// l_c = √(a·d_s) of a free depth `a` (zero out of contact).
pub fn contact_window_s(free_depth_m: f64, diameter_m: f64, feed_m_per_s: f64) -> f64 {
    if free_depth_m > 0.0 && feed_m_per_s > 0.0 {
        (free_depth_m * diameter_m).sqrt() / feed_m_per_s
    } else {
        0.0
    }
}

/// Windows up to this many (largest) steps are averaged by quadrature of the surface.
pub(super) const SHORT_WINDOW_STEPS: f64 = 2.0;

/// The mean over `[0, window_s]` from the running integral `integral` of the
/// surface, read at times from the window's start.
pub(super) fn window_mean(window_s: f64, integral: impl Fn(f64) -> f64) -> f64 {
    (integral(window_s) - integral(0.0)) / window_s
}

/// The mean of `f` over a short `[0, window_s]` by 4-point Gauss–Legendre quadrature
/// (exact for the history's interpolant within a step); `at_zero` when the window is
/// empty.
pub(super) fn filtered(window_s: f64, at_zero: f64, f: impl Fn(f64) -> f64) -> f64 {
    // Nodes and weights on [0, 1] (Abramowitz & Stegun 25.4.30, mapped).
    const NODES: [f64; 4] = [
        0.069_431_844_202_973_71,
        0.330_009_478_207_571_87,
        0.669_990_521_792_428_1,
        0.930_568_155_797_026_3,
    ];
    const WEIGHTS: [f64; 4] = [
        0.173_927_422_568_726_93,
        0.326_072_577_431_273_07,
        0.326_072_577_431_273_07,
        0.173_927_422_568_726_93,
    ];
    if window_s <= 0.0 {
        return at_zero;
    }
    NODES
        .iter()
        .zip(WEIGHTS)
        .map(|(x, w)| w * f(x * window_s))
        .sum()
}
