/* Integer arithmetic for the fixed-point estimator (fixed.h). */
#include "fixed.h"

#if defined(__GNUC__) || defined(__clang__)
#define CLZ32(x) __builtin_clz(x)
#else
static int CLZ32(uint32_t x)
{
    int n = 0;
    while (!(x & 0x80000000u)) {
        x <<= 1;
        ++n;
    }
    return n;
}
#endif

int ixi_fx_bits(uint64_t x)
{
    const uint32_t hi = (uint32_t)(x >> 32), lo = (uint32_t)x;
    if (hi) {
        return 64 - CLZ32(hi);
    }
    return lo ? 32 - CLZ32(lo) : 0;
}

int64_t ixi_fx_shift_wide(int64_t x, int s)
{
    if (s > 0) {
        return s > 62 ? 0 : (x + ((int64_t)1 << (s - 1))) >> s;
    }
    if (s < 0) {
        const int bits = ixi_fx_bits(x < 0 ? 0u - (uint64_t)x : (uint64_t)x);
        if (bits - s > 63) {
            return x < 0 ? -INT64_MAX : (x > 0 ? INT64_MAX : 0);
        }
        return x * ((int64_t)1 << -s);
    }
    return x;
}

uint32_t ixi_fx_div64_32(uint64_t u, uint32_t v)
{
    /* Knuth's algorithm D in base 2^16 (Hacker's Delight, divlu), v normalised. */
    const uint32_t vn1 = v >> 16, vn0 = v & 0xFFFFu;
    const uint32_t un32 = (uint32_t)(u >> 32), un10 = (uint32_t)u;
    const uint32_t un1 = un10 >> 16, un0 = un10 & 0xFFFFu;
    uint32_t q1 = un32 / vn1, rhat = un32 - q1 * vn1, un21, q0;
    while (q1 >= 0x10000u || q1 * vn0 > ((rhat << 16) | un1)) {
        --q1;
        rhat += vn1;
        if (rhat >= 0x10000u) {
            break;
        }
    }
    un21 = ((un32 << 16) | un1) - q1 * v;
    q0 = un21 / vn1;
    rhat = un21 - q0 * vn1;
    while (q0 >= 0x10000u || q0 * vn0 > ((rhat << 16) | un0)) {
        --q0;
        rhat += vn1;
        if (rhat >= 0x10000u) {
            break;
        }
    }
    return (q1 << 16) | q0;
}

/* x as a 32-bit mantissa in [2^31, 2^32) and the shift that made it: x = m 2^-e. */
static uint32_t normalised(uint64_t x, int *e)
{
    const int bits = ixi_fx_bits(x);
    *e = 32 - bits;
    return (uint32_t)(bits > 32 ? x >> (bits - 32) : x << (32 - bits));
}

int64_t ixi_fx_quotient(int64_t num, int64_t den, int shift)
{
    int en, ed, s;
    uint32_t n, d, q;
    int64_t result;
    if (num == 0 || den <= 0) {
        return 0;
    }
    n = normalised(num < 0 ? (uint64_t)-num : (uint64_t)num, &en);
    d = normalised((uint64_t)den, &ed);
    /* n / d in [1/2, 2) as q 2^-31: the high word n / 2 < d, so the quotient fits. */
    q = ixi_fx_div64_32((uint64_t)n << 31, d);
    /* num / den = (n 2^-en) / (d 2^-ed) = q 2^(ed - en - 31) */
    s = 31 + en - ed - shift;
    if (s > 0) {
        /* q 2^-s to nearest in 32 bits: the bit below the kept ones rounds (0 past 2^-32) */
        const uint32_t t = s <= 32 ? q >> (s - 1) : 0;
        result = (int64_t)((t >> 1) + (t & 1u));
    } else {
        result = ixi_fx_shift((int64_t)q, s);
    }
    return num < 0 ? -result : result;
}

/* ceil(sqrt((i + 1) 2^26)) for i = 16 ... 63: square roots' starting points from above. */
static const uint32_t start[48] = {
    33777, 34756, 35709, 36636, 37541, 38424, 39288, 40133, 40960, 41772, 42567, 43348,
    44116, 44870, 45612, 46341, 47060, 47768, 48465, 49152, 49830, 50499, 51160, 51811,
    52455, 53091, 53719, 54340, 54954, 55561, 56162, 56756, 57344, 57927, 58503, 59074,
    59639, 60199, 60754, 61304, 61849, 62389, 62924, 63455, 63982, 64504, 65022, 65536};

uint32_t ixi_fx_sqrt(uint64_t x)
{
    uint32_t root, top, guess32;
    uint64_t xn, guess, next;
    int e;
    if (x == 0) {
        return 0;
    }
    /* Normalise by an even shift into [2^62, 2^64): sqrt scales by half of it. */
    e = (64 - ixi_fx_bits(x)) & ~1;
    xn = x << e;
    /* 16 bits from the top word: Newton from above on the 32-bit divider, started from a
     * table of ceil(sqrt((i + 1) 2^26)) by its top six bits (within 3 %: two steps land
     * within one of the floor). */
    top = (uint32_t)(xn >> 32);
    guess32 = start[(top >> 26) - 16];
    guess32 = (guess32 + top / guess32) >> 1;
    guess32 = (guess32 + top / guess32) >> 1;
    while ((uint64_t)guess32 * guess32 > top) {
        --guess32;
    }
    root = guess32;
    /* One Newton step from above doubles the bits: x / g on the 64-by-32 divider. */
    guess = ((uint64_t)root + 1) << 16;
    if (guess > 0xFFFFFFFFu) {
        guess = 0xFFFFFFFFu;
    }
    if ((xn >> 32) >= guess) {
        return (uint32_t)(0xFFFFFFFFu >> (e / 2)); /* the top word all ones: 2^32 - 1/2 */
    }
    next = (guess + ixi_fx_div64_32(xn, (uint32_t)guess)) >> 1;
    while (next * next > xn) {
        --next; /* at most once or twice: Newton from above lands just over */
    }
    return (uint32_t)(next >> (e / 2));
}

int64_t ixi_fx_mul_shift_wide(int64_t a, int32_t b, int s)
{
    const int64_t hi = (int64_t)(a >> 32) * b;      /* a's high word, signed */
    const int64_t lo = (int64_t)(uint32_t)a * b;    /* its low word, unsigned: < 2^63 */
    const int64_t low_part = ixi_fx_shift(lo, s);
    return ixi_fx_shift(hi, s - 32) + low_part;
}
