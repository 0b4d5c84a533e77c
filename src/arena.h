// Memory DAQP allocates from during one solve: sized once, released as a whole.
#pragma once

#include <cstddef>
#include <vector>

namespace qpik {

class Arena {
 public:
  explicit Arena(std::size_t bytes = 0) : memory_(bytes / sizeof(Block) + 1) {}

  // While a Scope lives, DAQP allocates from the arena; an arena found too small grows for
  // the next solve (this one takes the rest from the heap).
  class Scope {
   public:
    explicit Scope(Arena& arena);
    ~Scope();

   private:
    Arena& arena_;
  };

  void* allocate(std::size_t size);
  bool owns(const void* pointer) const;
  long heap_allocations() const { return heap_allocations_; }

 private:
  struct alignas(std::max_align_t) Block {
    unsigned char bytes[alignof(std::max_align_t)];
  };
  std::vector<Block> memory_;
  std::size_t used_ = 0, wanted_ = 0;
  long heap_allocations_ = 0;
};

}  // namespace qpik
