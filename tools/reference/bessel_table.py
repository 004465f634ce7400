#!/usr/bin/env python3
"""Reference values of the Bessel functions J_n(x) for the sensor model's tests.

Computed with mpmath at 40 significant digits (mpmath.besselj, arbitrary precision),
printed with 20 significant digits: far beyond the 1e-12 the tests demand.
Regenerate: python3 tools/reference/bessel_table.py > crates/beatnote-sensor/data/bessel_jn.csv
"""
import mpmath

mpmath.mp.dps = 40
print("# n,x,J_n(x)  (mpmath %s, 40 digits; tools/reference/bessel_table.py)" % mpmath.__version__)
xs = [0.0, 1e-3, 0.1, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.8411837813, 2.0, 2.4048255577, 2.5, 3.0,
      3.5, 3.8317059702, 4.0, 4.5, 5.0, 8.0, 10.0, 15.0, 20.0]
for n in range(0, 16):
    for x in xs:
        v = mpmath.besselj(n, mpmath.mpf(repr(x)))
        print("%d,%r,%s" % (n, x, mpmath.nstr(v, 20, min_fixed=-1000, max_fixed=1000)))
