/*
 * The setpoint queue: a ring of wheel setpoints in wire units (50 µrad), fixed memory.
 *
 * Setpoints are queued in sequence order and executed from the front, so the queue holds
 * exactly the sequence numbers next_seq - level ... next_seq - 1 and stores no numbers.
 */
#ifndef IXI_QUEUE_H
#define IXI_QUEUE_H

#include <stdint.h>

#include "protocol.h"

#ifndef IXI_QUEUE_MAX
/* The robot's queue: 512 setpoints (1.02 s, 6 KB). The host build raises it to 65535, the
 * largest capacity INFO can announce, so that the twin takes any --capacity. */
#define IXI_QUEUE_MAX 512
#endif

typedef struct ixi_queue {
    int16_t items[IXI_QUEUE_MAX][IXI_WHEELS];
    uint32_t head;     /* index of the oldest */
    uint32_t level;    /* setpoints queued */
    uint32_t capacity; /* at most IXI_QUEUE_MAX */
} ixi_queue;

void ixi_queue_init(ixi_queue *queue, uint32_t capacity);
void ixi_queue_clear(ixi_queue *queue);
/* Room for `count` more? */
int ixi_queue_fits(const ixi_queue *queue, uint32_t count);
/* Append `count` setpoints (the caller checked the room). */
void ixi_queue_push_many(ixi_queue *queue, const int16_t (*setpoints)[IXI_WHEELS],
                         uint32_t count);
/* Take the oldest into `setpoint`; 0 when empty. */
int ixi_queue_pop(ixi_queue *queue, int16_t *setpoint);

#endif
