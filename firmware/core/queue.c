/* The setpoint queue (queue.h): a ring in fixed memory. */
#include "queue.h"

#include <string.h>

void ixi_queue_init(ixi_queue *queue, uint32_t capacity)
{
    queue->capacity = capacity < IXI_QUEUE_MAX ? capacity : IXI_QUEUE_MAX;
    ixi_queue_clear(queue);
}

void ixi_queue_clear(ixi_queue *queue)
{
    queue->head = 0;
    queue->level = 0;
}

int ixi_queue_fits(const ixi_queue *queue, uint32_t count)
{
    return count <= queue->capacity - queue->level;
}

void ixi_queue_push_many(ixi_queue *queue, const int16_t (*setpoints)[IXI_WHEELS],
                         uint32_t count)
{
    uint32_t at = queue->head + queue->level;
    uint32_t first;
    if (at >= queue->capacity) {
        at -= queue->capacity;
    }
    /* into the ring in at most two pieces: up to its end, then from its start */
    first = count < queue->capacity - at ? count : queue->capacity - at;
    memcpy(queue->items[at], setpoints, first * sizeof queue->items[0]);
    memcpy(queue->items[0], setpoints + first, (count - first) * sizeof queue->items[0]);
    queue->level += count;
}

int ixi_queue_pop(ixi_queue *queue, int16_t *setpoint)
{
    int w;
    if (queue->level == 0) {
        return 0;
    }
    for (w = 0; w < IXI_WHEELS; ++w) {
        setpoint[w] = queue->items[queue->head][w];
    }
    ++queue->head;
    if (queue->head == queue->capacity) {
        queue->head = 0;
    }
    --queue->level;
    return 1;
}
