/* FEEDFORWARD's checks and design (feedforward.h). */
#include "feedforward.h"

#include <string.h>

#define MANTISSA_LIMIT 1073741824 /* 2^30: every integer of a design is below it */
#define EXPONENT_BITS 0x7F800000u
#define MAGNITUDE_BITS 0x7FFFFFFFu

static float float_of(uint32_t bits)
{
    float value;
    memcpy(&value, &bits, sizeof value);
    return value;
}

static int within(int32_t v)
{
    return v > -MANTISSA_LIMIT && v < MANTISSA_LIMIT;
}

/* a0 s^3 + a1 s^2 + a2 s + a3 has every root in Re < 0: every coefficient of a0's sign and
 * a1 a2 > a0 a3 (Routh-Hurwitz), the products rounded to float32. */
static int hurwitz(const uint32_t *den)
{
    const float a0 = float_of(den[0]), a1 = float_of(den[1]);
    const float a2 = float_of(den[2]), a3 = float_of(den[3]);
    const int positive = a0 > 0.0f;
    int i;
    for (i = 1; i < 4; ++i) {
        const float v = float_of(den[i]);
        if (positive ? !(v > 0.0f) : !(v < 0.0f)) {
            return 0;
        }
    }
    return a1 * a2 > a0 * a3;
}

int ixi_feedforward_valid(const ixi_feedforward_request *r, int differenced)
{
    int i;
    if (r->wheel >= IXI_WHEELS || (r->flags & ~IXI_FEEDFORWARD_NOMINAL) != 0 || r->reserved != 0) {
        return 0;
    }
    if (r->flags & IXI_FEEDFORWARD_NOMINAL) {
        return 1;
    }
    for (i = 0; i < 4; ++i) {
        if ((r->num[i] & EXPONENT_BITS) == EXPONENT_BITS ||
            (r->den[i] & EXPONENT_BITS) == EXPONENT_BITS) {
            return 0; /* an infinity or a NaN */
        }
    }
    if ((r->den[0] & MAGNITUDE_BITS) == 0 || !hurwitz(r->den)) {
        return 0;
    }
    /* A zero at s = 0 exactly (num[3] = +-0) runs on differenced references, as the nominal
     * integrating feedforward does; the loop runs one kind only. */
    if (((r->num[3] & MAGNITUDE_BITS) == 0) != (differenced != 0)) {
        return 0;
    }
    if (r->steady_shift < 1 || r->steady_shift > 62 || !within(r->d)) {
        return 0;
    }
    for (i = 0; i < 9; ++i) {
        if (!within(r->a[i])) {
            return 0;
        }
    }
    for (i = 0; i < 3; ++i) {
        if (!within(r->b[i]) || !within(r->c[i]) || !within(r->steady[i])) {
            return 0;
        }
    }
    return 1;
}

void ixi_feedforward_design_of(const ixi_feedforward_request *r, ixi_feedforward_design *out)
{
    int i, j;
    out->filter.order = 3;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            out->filter.a[i][j] = r->a[3 * i + j];
        }
        out->filter.b[i] = r->b[i];
        out->filter.c[i] = r->c[i];
        out->steady[i] = r->steady[i];
    }
    out->filter.d = r->d;
    out->differenced = (r->num[3] & MAGNITUDE_BITS) == 0;
    out->steady_shift = r->steady_shift;
}
