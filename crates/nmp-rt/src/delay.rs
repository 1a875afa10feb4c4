//! Delay lines with fractional read-out (Lagrange interpolation).
//!
//! A [`DelayLine`] is a ring buffer of `N` samples held inline (no allocation); a
//! [`FractionalDelay`] holds the Lagrange interpolation taps of a delay of `D` samples, `D` not
//! necessarily an integer. The taps are placed around `D` so that `D` lies in the central
//! interval of the interpolator (`floor(D) - (order-1)/2 … floor(D) + (order+1)/2`): odd-order
//! Lagrange interpolators placed this way have a gain of at most one at every frequency, which
//! keeps the recursive lines of the wave model ([`crate::wave`]) stable for any reflection
//! coefficient below one. Near `D = 0` the order is lowered until the taps start at the current
//! sample.

/// Largest interpolation order.
pub const MAX_ORDER: usize = 7;

/// A ring buffer of the last `N` samples.
#[derive(Debug, Clone, PartialEq)]
pub struct DelayLine<const N: usize> {
    buf: [f64; N],
    head: usize,
}

impl<const N: usize> Default for DelayLine<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> DelayLine<N> {
    /// An empty (all-zero) line.
    pub const fn new() -> Self {
        Self {
            buf: [0.0; N],
            head: 0,
        }
    }

    /// The number of samples held.
    pub const fn capacity(&self) -> usize {
        N
    }

    /// Stores the newest sample.
    #[inline]
    pub fn push(&mut self, x: f64) {
        if N == 0 {
            return;
        }
        self.head = if self.head + 1 == N { 0 } else { self.head + 1 };
        self.buf[self.head] = x;
    }

    /// What the next [`DelayLine::push`] overwrites: the head and the slot after it, for
    /// [`DelayLine::undo_push`].
    #[inline(always)]
    pub(crate) fn before_push(&self) -> (usize, f64) {
        if N == 0 {
            return (0, 0.0);
        }
        let next = if self.head + 1 == N { 0 } else { self.head + 1 };
        (self.head, self.buf[next])
    }

    /// Undoes the one push after [`DelayLine::before_push`] returned `saved`.
    #[inline(always)]
    pub(crate) fn undo_push(&mut self, saved: (usize, f64)) {
        if N == 0 {
            return;
        }
        self.buf[self.head] = saved.1;
        self.head = saved.0;
    }

    /// The sample pushed `k` pushes ago (`k = 0`: the newest); zero beyond the capacity.
    #[inline]
    pub fn tap(&self, k: usize) -> f64 {
        if k >= N {
            return 0.0;
        }
        let i = if k <= self.head {
            self.head - k
        } else {
            self.head + N - k
        };
        self.buf[i]
    }

    /// The newest sample delayed by `d` (taps counted from the newest sample, tap 0).
    #[inline]
    pub fn read(&self, d: &FractionalDelay) -> f64 {
        let mut acc = 0.0;
        for (i, h) in d.taps().iter().enumerate() {
            acc += h * self.tap(d.first + i);
        }
        acc
    }

    /// For a recursion `y_n = x_n + g · y(n - D)` whose line holds the outputs up to `y_{n-1}`
    /// (not yet `y_n`): the part of the delayed read that is known, and the weight `h_0` of the
    /// unknown current output (non-zero only when `D < 2`), so that `y(n-D) = known + h_0 y_n`.
    #[inline]
    pub fn read_before_push(&self, d: &FractionalDelay) -> (f64, f64) {
        let mut acc = 0.0;
        let mut h0 = 0.0;
        for (i, h) in d.taps().iter().enumerate() {
            let k = d.first + i;
            if k == 0 {
                h0 = *h;
            } else {
                acc += h * self.tap(k - 1);
            }
        }
        (acc, h0)
    }

    /// Clears the line.
    pub fn reset(&mut self) {
        self.buf = [0.0; N];
        self.head = 0;
    }
}

/// Lagrange taps of a fractional delay of `D` samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FractionalDelay {
    first: usize,
    len: usize,
    h: [f64; MAX_ORDER + 1],
}

impl FractionalDelay {
    /// Taps of the order-`order` Lagrange interpolator (odd, `1 ≤ order ≤ 7`) for a delay of
    /// `delay` samples, `h_i = Π_{k≠i} (D - k)/(i - k)` on the taps `first … first + order`.
    /// `None` if the delay is negative or not finite, or the order is even or out of range.
    /// An integer delay gives the single tap `1` (exact).
    pub fn lagrange(delay: f64, order: usize) -> Option<Self> {
        if !(delay.is_finite() && delay >= 0.0)
            || order == 0
            || order > MAX_ORDER
            || order.is_multiple_of(2)
        {
            return None;
        }
        // floor for a non-negative value (no std)
        let whole = delay as usize;
        let frac = delay - whole as f64;
        let mut h = [0.0; MAX_ORDER + 1];
        if frac == 0.0 {
            h[0] = 1.0;
            return Some(Self {
                first: whole,
                len: 1,
                h,
            });
        }
        // lower the order until the central placement starts at tap 0 or later
        let mut order = order;
        while (order - 1) / 2 > whole {
            order -= 2;
        }
        let first = whole - (order - 1) / 2;
        for (i, slot) in h.iter_mut().enumerate().take(order + 1) {
            let mut v = 1.0;
            for k in 0..=order {
                if k != i {
                    v *= (delay - (first + k) as f64) / (i as f64 - k as f64);
                }
            }
            *slot = v;
        }
        Some(Self {
            first,
            len: order + 1,
            h,
        })
    }

    /// The taps, applied to the samples `first, first + 1, …` pushes ago.
    pub fn taps(&self) -> &[f64] {
        &self.h[..self.len]
    }

    /// The index of the first tap (samples ago).
    pub const fn first(&self) -> usize {
        self.first
    }

    /// The oldest sample read (samples ago): a line must hold at least this plus one.
    pub const fn reach(&self) -> usize {
        self.first + self.len - 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ring_buffer_taps() {
        let mut d = DelayLine::<4>::new();
        for k in 1..=6 {
            d.push(k as f64);
        }
        assert_eq!(
            [d.tap(0), d.tap(1), d.tap(2), d.tap(3)],
            [6.0, 5.0, 4.0, 3.0]
        );
        assert_eq!(d.tap(4), 0.0);
    }

    #[test]
    fn lagrange_reproduces_polynomials_up_to_its_order() {
        // a cubic sampled at integers, read at a fractional delay, is exact for order 3
        let f = |t: f64| 0.3 * t * t * t - t * t + 2.0 * t - 1.0;
        for delay in [0.25, 1.5, 2.7, 10.4] {
            let fd = FractionalDelay::lagrange(delay, 3).unwrap();
            let mut line = DelayLine::<32>::new();
            let n = 20;
            for k in 0..=n {
                line.push(f(k as f64));
            }
            let want = f(n as f64 - delay);
            let got = line.read(&fd);
            // near zero the order is lowered to 1: linear interpolation, error ≤ max|f''|/8
            let tol = if delay < 1.0 {
                0.3 * 6.0 * 20.0 / 8.0
            } else {
                1e-9
            };
            assert!((got - want).abs() < tol, "{delay}: {got} vs {want}");
        }
        assert!(FractionalDelay::lagrange(-1.0, 3).is_none());
        assert!(FractionalDelay::lagrange(1.0, 2).is_none());
        assert_eq!(FractionalDelay::lagrange(5.0, 3).unwrap().taps(), &[1.0]);
    }

    #[test]
    fn central_lagrange_gain_is_at_most_one() {
        for order in [1usize, 3, 5, 7] {
            for delay in [3.1, 3.5, 3.9] {
                let fd = FractionalDelay::lagrange(delay, order).unwrap();
                for j in 0..=200 {
                    let w = core::f64::consts::PI * j as f64 / 200.0;
                    let (mut re, mut im) = (0.0, 0.0);
                    for (i, h) in fd.taps().iter().enumerate() {
                        let k = (fd.first() + i) as f64;
                        // cos/sin by a short series would do; the test uses the std-free recurrences
                        re += h * cos(w * k);
                        im -= h * sin(w * k);
                    }
                    let g = re * re + im * im;
                    assert!(g <= 1.0 + 1e-12, "order {order} D {delay} w {w}: {g}");
                }
            }
        }
    }

    // libm-free trigonometry for the test (the crate itself needs none): Taylor series after
    // reduction to [-π, π], accurate to rounding
    fn sin(x: f64) -> f64 {
        cos(x - core::f64::consts::FRAC_PI_2)
    }
    fn cos(x: f64) -> f64 {
        let tau = 2.0 * core::f64::consts::PI;
        let mut x = x % tau;
        if x > core::f64::consts::PI {
            x -= tau;
        } else if x < -core::f64::consts::PI {
            x += tau;
        }
        let (mut term, mut sum) = (1.0, 1.0);
        for k in 1..40 {
            term *= -x * x / ((2 * k - 1) as f64 * (2 * k) as f64);
            sum += term;
        }
        sum
    }
}
