// The arena DAQP allocates from while a plan solves: bump allocation, released as a whole.
#define QPIK_DAQP_ARENA_IMPLEMENTATION
#include "arena.h"

#include <cstdlib>
#include <cstring>

#include "daqp_arena.h"

namespace qpik {
namespace {
thread_local Arena* current = nullptr;
constexpr std::size_t kAlign = alignof(std::max_align_t);
}  // namespace

Arena::Scope::Scope(Arena& arena) : arena_(arena) {
  arena_.used_ = 0;
  arena_.wanted_ = 0;
  current = &arena_;
}

Arena::Scope::~Scope() {
  current = nullptr;
  if (arena_.wanted_ > arena_.memory_.size() * sizeof(Block)) {
    arena_.memory_.resize(2 * arena_.wanted_ / sizeof(Block) + 1);  // the next solve fits
  }
}

void* Arena::allocate(std::size_t size) {
  const std::size_t aligned = (size + kAlign - 1) / kAlign * kAlign;
  wanted_ += aligned;
  if (used_ + aligned > memory_.size() * sizeof(Block)) {
    ++heap_allocations_;
    return std::malloc(size);
  }
  void* pointer = reinterpret_cast<char*>(memory_.data()) + used_;
  used_ += aligned;
  return pointer;
}

bool Arena::owns(const void* pointer) const {
  const char* base = reinterpret_cast<const char*>(memory_.data());
  const char* at = static_cast<const char*>(pointer);
  return at >= base && at < base + memory_.size() * sizeof(Block);
}

}  // namespace qpik

extern "C" {

void* qpik_daqp_malloc(size_t size) {
  return qpik::current != nullptr ? qpik::current->allocate(size) : std::malloc(size);
}

void* qpik_daqp_calloc(size_t count, size_t size) {
  void* pointer = qpik_daqp_malloc(count * size);
  if (pointer != nullptr) std::memset(pointer, 0, count * size);
  return pointer;
}

void qpik_daqp_free(void* pointer) {
  if (pointer == nullptr || (qpik::current != nullptr && qpik::current->owns(pointer))) return;
  std::free(pointer);
}

}  // extern "C"
