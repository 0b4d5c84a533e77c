/* DAQP's allocations, served from the arena of the plan that is solving (arena.cpp), so that a
 * step allocates nothing on the heap. Force-included into DAQP's C sources by CMakeLists.txt. */
#ifndef QPIK_DAQP_ARENA_H
#define QPIK_DAQP_ARENA_H

#include <stddef.h>
#include <stdlib.h>

#ifdef __cplusplus
extern "C" {
#endif
void* qpik_daqp_malloc(size_t size);
void* qpik_daqp_calloc(size_t count, size_t size);
void qpik_daqp_free(void* pointer);
#ifdef __cplusplus
}
#endif

#ifndef QPIK_DAQP_ARENA_IMPLEMENTATION
#define malloc(size) qpik_daqp_malloc(size)
#define calloc(count, size) qpik_daqp_calloc(count, size)
#define free(pointer) qpik_daqp_free(pointer)
#endif

#endif
