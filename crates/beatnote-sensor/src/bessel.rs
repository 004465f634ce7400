//! Bessel functions of the first kind J_n(x), integer order, real argument: the
//! Jacobi–Anger coefficients of a Mach–Zehnder modulator (SPEC §4).
//!
//! No well-kept crate gave all integer orders to 1e-12 without pulling in a large
//! special-function library, so: the power series for |x| ≤ 8 (terms stay below
//! ~e^|x|, so cancellation costs < 1e-13), Miller's backward recurrence beyond.
//! Tested against mpmath at 40 digits (data/bessel_jn.csv, tools/reference/).

/// J_n(x) for any integer n and finite x.
pub fn bessel_j(n: i32, x: f64) -> f64 {
    // J_{−n} = (−1)ⁿ J_n and J_n(−x) = (−1)ⁿ J_n(x).
    let sign = |k: i32| if k % 2 == 0 { 1.0 } else { -1.0 };
    if n < 0 {
        return sign(n) * bessel_j(-n, x);
    }
    if x < 0.0 {
        return sign(n) * bessel_j(n, -x);
    }
    if x <= 8.0 {
        series(n as u32, x)
    } else {
        miller(n as u32, x)
    }
}

fn series(n: u32, x: f64) -> f64 {
    let h = x / 2.0;
    let mut term = 1.0;
    for k in 1..=n {
        term *= h / k as f64;
    }
    let mut sum = term;
    let h2 = h * h;
    let mut k = 0u32;
    loop {
        k += 1;
        term *= -h2 / (k as f64 * (k + n) as f64);
        sum += term;
        if term.abs() < 1e-17 * sum.abs().max(1e-300) && k as f64 > h {
            return sum;
        }
        if term == 0.0 {
            return sum;
        }
    }
}

fn miller(n: u32, x: f64) -> f64 {
    // Start well above both n and x; recur downward (stable), normalise with
    // J₀ + 2 Σ J_{2k} = 1.
    let top = (n.max(x as u32) + 20 + (40.0 * x.max(n as f64)).sqrt() as u32) | 1;
    let (mut next, mut cur) = (0.0f64, 1e-300f64);
    let mut sum = 0.0;
    let mut result = 0.0;
    for k in (1..=top).rev() {
        let prev = 2.0 * k as f64 / x * cur - next;
        next = cur;
        cur = prev;
        // cur is now j_{k−1}.
        if k - 1 == n {
            result = cur;
        }
        if (k - 1) % 2 == 0 && k - 1 > 0 {
            sum += 2.0 * cur;
        }
        if cur.abs() > 1e250 {
            cur *= 1e-250;
            next *= 1e-250;
            sum *= 1e-250;
            result *= 1e-250;
        }
    }
    sum += cur;
    result / sum
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_mpmath_to_1e_12() {
        let table = include_str!("../data/bessel_jn.csv");
        let mut checked = 0;
        for line in table.lines().filter(|l| !l.starts_with('#')) {
            let mut f = line.split(',');
            let n: i32 = f.next().unwrap().parse().unwrap();
            let x: f64 = f.next().unwrap().parse().unwrap();
            let want: f64 = f.next().unwrap().parse().unwrap();
            let got = bessel_j(n, x);
            assert!(
                (got - want).abs() <= 1e-12,
                "J_{n}({x}) = {got:e}, mpmath {want:e}"
            );
            if want.abs() > 1e-3 {
                assert!(
                    (got - want).abs() <= 1e-12 * want.abs().max(1.0)
                        && (got / want - 1.0).abs() < 1e-11
                );
            }
            checked += 1;
        }
        assert!(checked >= 16 * 23);
    }

    #[test]
    fn symmetries_and_paper_constants() {
        assert!((bessel_j(-3, 1.7) + bessel_j(3, 1.7)).abs() < 1e-16);
        assert!((bessel_j(2, -1.7) - bessel_j(2, 1.7)).abs() < 1e-16);
        // Paper §V: κ_n = J_{2n−1}(1)² and 2 J₁(1).
        assert!((bessel_j(1, 1.0).powi(2) - 0.1936).abs() < 5e-5);
        assert!((bessel_j(3, 1.0).powi(2) - 3.83e-4).abs() < 5e-7);
        assert!((bessel_j(5, 1.0).powi(2) - 6.2e-8).abs() < 5e-10);
        assert!((2.0 * bessel_j(1, 1.0) - 0.8801).abs() < 5e-5);
    }
}
