/*
 * FEEDFORWARD (docs/protocol.md): the checks a host-installed feedforward must pass, and its
 * fixed-point design (design.h) out of the message. Python reference:
 * studio/robot/feedforward.py (feedforward_valid), which refuses exactly what this refuses.
 */
#ifndef IXI_FEEDFORWARD_H
#define IXI_FEEDFORWARD_H

#include "design.h"
#include "protocol.h"

/* 1 when `r` may be installed on a loop whose nominal feedforward is `differenced` (or 0):
 * wheel 0-5, flags and reserved 0 but the nominal bit; unless nominal, F(s) finite, third
 * order, stable (Hurwitz, in float32 as the Python reference computes it), with a zero at
 * s = 0 exactly where the nominal one runs on differenced references and only there, and
 * every integer within the fixed point's range. */
int ixi_feedforward_valid(const ixi_feedforward_request *r, int differenced);

/* The design `r` carries (a valid, non-nominal request). */
void ixi_feedforward_design_of(const ixi_feedforward_request *r, ixi_feedforward_design *out);

#endif
