// numpy's np.random.default_rng(seed).random(): SeedSequence(seed) → PCG64 → doubles in [0, 1),
// the same stream as numpy's for a seed below 2¹²⁸, drawn without Python.
#pragma once

#include <cstdint>

namespace qpik {

class NumpyRandom {
 public:
  // The seed below 2¹²⁸ as (low, high) 64-bit halves.
  NumpyRandom(std::uint64_t low, std::uint64_t high) {
    // SeedSequence: the seed as 32-bit words (least significant first, as many as it takes; 0
    // is one word), mixed into a pool of 4 words, then 8 words of state (generate_state(4,
    // uint64)).
    const std::uint32_t entropy[4] = {
        static_cast<std::uint32_t>(low), static_cast<std::uint32_t>(low >> 32),
        static_cast<std::uint32_t>(high), static_cast<std::uint32_t>(high >> 32)};
    int words = 4;
    while (words > 1 && entropy[words - 1] == 0) --words;
    std::uint32_t hash = 0x43b0d7e5, pool[4];
    auto hashmix = [&hash](std::uint32_t value) {
      value ^= hash;
      hash *= 0x931e8875;
      value *= hash;
      return value ^ (value >> 16);
    };
    auto mix = [](std::uint32_t x, std::uint32_t y) {
      const std::uint32_t result = 0xca01f9dd * x - 0x4973f715 * y;
      return result ^ (result >> 16);
    };
    for (int i = 0; i < 4; ++i) pool[i] = hashmix(i < words ? entropy[i] : 0);
    for (int source = 0; source < 4; ++source) {
      for (int target = 0; target < 4; ++target) {
        if (source != target) pool[target] = mix(pool[target], hashmix(pool[source]));
      }
    }
    std::uint32_t state[8];
    std::uint32_t constant = 0x8b51f9dd;
    for (int i = 0; i < 8; ++i) {
      std::uint32_t value = pool[i % 4] ^ constant;
      constant *= 0x58f38ded;
      value *= constant;
      state[i] = value ^ (value >> 16);
    }
    auto word = [&state](int k) {
      return static_cast<std::uint64_t>(state[2 * k]) |
             static_cast<std::uint64_t>(state[2 * k + 1]) << 32;
    };
    // PCG64(seed = words 0, 1; increment = words 2, 3), each 128 bits, the first word high.
    const Uint128 initial = static_cast<Uint128>(word(0)) << 64 | word(1);
    const Uint128 sequence = static_cast<Uint128>(word(2)) << 64 | word(3);
    increment_ = sequence << 1 | 1;
    state_ = 0;
    step();
    state_ += initial;
    step();
  }

  // The next double: the top 53 bits of the next 64-bit output, over 2⁵³.
  double next() {
    step();
    const std::uint64_t folded =
        static_cast<std::uint64_t>(state_ >> 64) ^ static_cast<std::uint64_t>(state_);
    const unsigned rotation = static_cast<unsigned>(state_ >> 122);
    const std::uint64_t output = folded >> rotation | folded << ((64 - rotation) & 63);
    return static_cast<double>(output >> 11) * (1.0 / 9007199254740992.0);
  }

 private:
  using Uint128 = unsigned __int128;
  void step() {
    constexpr Uint128 kMultiplier =
        static_cast<Uint128>(2549297995355413924ULL) << 64 | 4865540595714422341ULL;
    state_ = state_ * kMultiplier + increment_;
  }
  Uint128 state_, increment_;
};

}  // namespace qpik
