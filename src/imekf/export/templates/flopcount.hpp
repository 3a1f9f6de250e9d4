// imekf: a number type that counts its floating-point operations, for counting
// the operations of one step of the generated C (compiled as C++ with
// -DIMEKF_EKF_REAL=counted_real -include flopcount.hpp). Not part of the export.
#ifndef IMEKF_FLOPCOUNT_HPP
#define IMEKF_FLOPCOUNT_HPP
#include <math.h>

struct flop_counts { long add, mul, div, sqrt, call; };
extern flop_counts g_counts;

struct counted_real {
    double v;
    counted_real() : v(0.0) {}
    counted_real(double x) : v(x) {}
    counted_real(float x) : v(x) {}
    counted_real(int x) : v(x) {}
    counted_real &operator+=(const counted_real &o) { ++g_counts.add; v += o.v; return *this; }
};

inline counted_real operator+(counted_real a, counted_real b) { ++g_counts.add; return a.v + b.v; }
inline counted_real operator-(counted_real a, counted_real b) { ++g_counts.add; return a.v - b.v; }
inline counted_real operator*(counted_real a, counted_real b) { ++g_counts.mul; return a.v * b.v; }
inline counted_real operator/(counted_real a, counted_real b) { ++g_counts.div; return a.v / b.v; }
inline counted_real operator-(counted_real a) { return -a.v; }
inline bool operator<(counted_real a, counted_real b) { return a.v < b.v; }
inline bool operator<=(counted_real a, counted_real b) { return a.v <= b.v; }
inline bool operator>(counted_real a, counted_real b) { return a.v > b.v; }
inline bool operator>=(counted_real a, counted_real b) { return a.v >= b.v; }
inline bool operator==(counted_real a, counted_real b) { return a.v == b.v; }

#define IMEKF_COUNTED_1(name, fn, kind) \
    inline counted_real name(counted_real a) { kind; return fn(a.v); }
#define IMEKF_COUNTED_2(name, fn, kind) \
    inline counted_real name(counted_real a, counted_real b) { kind; return fn(a.v, b.v); }
IMEKF_COUNTED_1(sqrtf, sqrt, ++g_counts.sqrt)
IMEKF_COUNTED_1(sqrt, sqrt, ++g_counts.sqrt)
IMEKF_COUNTED_1(expm1f, expm1, ++g_counts.call)
IMEKF_COUNTED_1(expm1, expm1, ++g_counts.call)
IMEKF_COUNTED_1(sinf, sin, ++g_counts.call)
IMEKF_COUNTED_1(sin, sin, ++g_counts.call)
IMEKF_COUNTED_1(cosf, cos, ++g_counts.call)
IMEKF_COUNTED_1(cos, cos, ++g_counts.call)
IMEKF_COUNTED_1(fabsf, fabs, (void)0)
IMEKF_COUNTED_1(fabs, fabs, (void)0)
IMEKF_COUNTED_2(copysignf, copysign, (void)0)
IMEKF_COUNTED_2(copysign, copysign, (void)0)
IMEKF_COUNTED_2(hypotf, hypot, ++g_counts.call)
IMEKF_COUNTED_2(hypot, hypot, ++g_counts.call)
IMEKF_COUNTED_2(atan2f, atan2, ++g_counts.call)
IMEKF_COUNTED_2(atan2, atan2, ++g_counts.call)
#endif
