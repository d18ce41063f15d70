/* seat_arena.c: the static buffer behind DAQP's workspace (see seat_arena.h). */
#include <stddef.h>
#include <stdint.h>
#include "seat_arena.h"
#undef malloc
#undef free

#define SEAT_ARENA_BYTES 8008
#define SEAT_ARENA_ALIGN 16
static union { double d; long long l; void *p; unsigned char b[SEAT_ARENA_BYTES]; } seat_arena;
static size_t seat_arena_used = 0;
static int seat_arena_live = 0;

void *seat_arena_malloc(size_t bytes) {
    size_t need = (bytes + SEAT_ARENA_ALIGN - 1) / SEAT_ARENA_ALIGN * SEAT_ARENA_ALIGN;
    void *block;
    if (bytes == 0 || need > SEAT_ARENA_BYTES - seat_arena_used) return NULL;
    block = seat_arena.b + seat_arena_used;
    seat_arena_used += need;
    seat_arena_live++;
    return block;
}

void seat_arena_free(void *block) {
    if (block == NULL) return;
    if (--seat_arena_live <= 0) {
        seat_arena_live = 0;
        seat_arena_used = 0;
    }
}
