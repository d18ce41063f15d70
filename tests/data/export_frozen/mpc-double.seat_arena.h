/* seat_arena.h: DAQP's malloc/free on a static buffer (no heap at run time).
 * The generated QP sets DAQP's workspace up and frees it on every call, last in first out,
 * so a bump allocator that rewinds when every block is freed is enough. */
#ifndef SEAT_ARENA_H
#define SEAT_ARENA_H
#include <stddef.h>
void *seat_arena_malloc(size_t bytes);
void seat_arena_free(void *block);
#define malloc(bytes) seat_arena_malloc(bytes)
#define free(block) seat_arena_free(block)
#endif
