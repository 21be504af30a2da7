// CPython's math.hypot for two finite or non-finite doubles (Modules/mathmodule.c,
// vector_norm, CPython 3.11 and later; PSF licence), so that the native backend's
// distances round exactly as the Python backend's (glibc's hypot differs from it in the
// last bit for ~0.6 % of random inputs, measured).
#pragma once

#include <cfloat>
#include <cmath>

namespace osn {

struct DoubleLength {
    double hi, lo;
};

inline DoubleLength dl_fast_sum(double a, double b) {
    const double x = a + b;
    return {x, (a - x) + b};
}

// the exact product as hi + lo (lo by fma: the same bits as Dekker's split)
inline DoubleLength dl_mul(double x, double y) {
    const double z = x * y;
    return {z, std::fma(x, y, -z)};
}

inline double vector_norm2(double v0, double v1, double max) {
    if (std::isinf(max)) return max;
    if (std::isnan(v0) || std::isnan(v1)) return NAN;
    if (max == 0.0) return max;
    int max_e;
    std::frexp(max, &max_e);
    if (max_e < -1023) return DBL_MIN * vector_norm2(v0 / DBL_MIN, v1 / DBL_MIN, max / DBL_MIN);
    const double scale = std::ldexp(1.0, -max_e);
    double csum = 1.0, frac1 = 0.0, frac2 = 0.0;
    const double vec[2] = {v0, v1};
    for (double x : vec) {
        x *= scale;                                  // lossless scaling
        const DoubleLength pr = dl_mul(x, x);        // lossless squaring
        const DoubleLength sm = dl_fast_sum(csum, pr.hi);  // lossless addition
        csum = sm.hi;
        frac1 += pr.lo;                              // lossy addition
        frac2 += sm.lo;                              // lossy addition
    }
    double h = std::sqrt(csum - 1.0 + (frac1 + frac2));
    const DoubleLength pr = dl_mul(-h, h);
    const DoubleLength sm = dl_fast_sum(csum, pr.hi);
    csum = sm.hi;
    frac1 += pr.lo;
    frac2 += sm.lo;
    const double x = csum - 1.0 + (frac1 + frac2);
    h += x / (2.0 * h);  // differential correction
    return h / scale;
}

// math.hypot(x, y)
inline double py_hypot(double x, double y) {
    const double a = std::fabs(x), b = std::fabs(y);
    double max = 0.0;
    if (a > max) max = a;
    if (b > max) max = b;
    return vector_norm2(a, b, max);
}

}  // namespace osn
