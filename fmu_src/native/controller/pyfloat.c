/* Python's float operations that CPython computes itself rather than by the libm call of the same name, so
   that the C twins round as their Python twins do (tests/twins/ compares each with the builtin, bit for bit). */
#include <math.h>

#include "pyfloat.h"

/* Python's min(a, b): a unless b < a */
double py_min(double a, double b)
{
    return b < a ? b : a;
}

/* Python's max(a, b): a unless b > a */
double py_max(double a, double b)
{
    return b > a ? b : a;
}

/* Python's float modulo: the sign of the divisor */
double py_mod(double a, double b)
{
    double mod = fmod(a, b);
    if (mod != 0.0) {
        if ((b < 0.0) != (mod < 0.0))
            mod += b;
    } else {
        mod = copysign(0.0, b);
    }
    return mod;
}

/* math.hypot(x, y) of CPython 3.11 (Modules/mathmodule.c, vector_norm for two finite values):
   exact squares by Veltkamp splitting, compensated sums, one correction step; correctly
   rounded, which libm's hypot is not. */
double py_hypot(double x, double y)
{
    const double T27 = 134217729.0; /* 2**27 + 1 */
    double values[2], max, scale, csum = 1.0, frac1 = 0.0, frac2 = 0.0, frac3 = 0.0, h, oldcsum, t, hi, lo, v;
    int max_e, i;
    values[0] = fabs(x);
    values[1] = fabs(y);
    if (isinf(values[0]) || isinf(values[1])) /* Python's: an infinity wins over a NaN */
        return INFINITY;
    if (isnan(values[0]) || isnan(values[1]))
        return NAN;
    max = values[1] > values[0] ? values[1] : values[0];
    if (max == 0.0)
        return max;
    frexp(max, &max_e);
    if (max_e < -1023) { /* subnormal: ldexp(1.0, -max_e) would overflow */
        for (i = 0; i < 2; i++) {
            v = values[i] / max;
            v = v * v;
            oldcsum = csum;
            csum += v;
            frac1 += (oldcsum - csum) + v;
        }
        return max * sqrt(csum - 1.0 + frac1);
    }
    scale = ldexp(1.0, -max_e);
    for (i = 0; i < 2; i++) {
        v = values[i] * scale;
        t = v * T27;
        hi = t - (t - v);
        lo = v - hi;
        v = hi * hi;
        oldcsum = csum;
        csum += v;
        frac1 += (oldcsum - csum) + v;
        v = 2.0 * hi * lo;
        oldcsum = csum;
        csum += v;
        frac2 += (oldcsum - csum) + v;
        frac3 += lo * lo;
    }
    h = sqrt(csum - 1.0 + (frac1 + frac2 + frac3));
    t = h * T27;
    hi = t - (t - h);
    lo = h - hi;
    v = -hi * hi;
    oldcsum = csum;
    csum += v;
    frac1 += (oldcsum - csum) + v;
    v = -2.0 * hi * lo;
    oldcsum = csum;
    csum += v;
    frac2 += (oldcsum - csum) + v;
    v = -lo * lo;
    oldcsum = csum;
    csum += v;
    frac3 += (oldcsum - csum) + v;
    v = csum - 1.0 + (frac1 + frac2 + frac3);
    return (h + v / (2.0 * h)) / scale;
}
