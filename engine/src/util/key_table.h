// A hash table from 64-bit keys to 32-bit values, for the builder's and the GPU encoder's
// millions of grid positions. std::unordered_map allocates a node per key and follows a
// pointer and a division per lookup, which made its lookups most of the time of those
// single-threaded phases; this is one array with linear probing. find() may run on many
// threads at once while nothing inserts; insert_all() inserts on all threads.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <utility>
#include <vector>

#include "util/parallel.h"

namespace vkadf {

class KeyTable {
public:
    static constexpr std::uint32_t kNone = ~std::uint32_t(0);
    static constexpr std::uint64_t kEmpty = ~std::uint64_t(0);  // the one key that cannot be stored

    std::uint32_t find(std::uint64_t key) const {
        if (slots_.empty()) return kNone;
        for (std::size_t i = slot_of(key);; i = next(i)) {
            const Slot& s = slots_[i];
            if (s.key == key) return s.value;
            if (s.key == kEmpty) return kNone;
        }
    }

    // The value of `key`, inserting `value` for it first if it has none; .second: inserted.
    std::pair<std::uint32_t, bool> find_or_insert(std::uint64_t key, std::uint32_t value) {
        reserve(size_ + 1);
        std::size_t i = slot_of(key);
        for (; slots_[i].key != kEmpty; i = next(i))
            if (slots_[i].key == key) return {slots_[i].value, false};
        slots_[i] = {key, value};
        ++size_;
        return {value, true};
    }

    // Adds keys[i] -> first_value + i for every i, on all threads. The keys must be distinct
    // and not in the table yet. A slot is claimed by swapping its key in atomically: where a
    // key lands then depends on timing, what find() returns for it does not.
    void insert_all(const std::vector<std::uint64_t>& keys, std::uint32_t first_value) {
        reserve(size_ + keys.size());
        parallel_for(keys.size(), 4096, [&](std::size_t begin, std::size_t end) {
            for (std::size_t k = begin; k < end; ++k) claim(keys[k], first_value + std::uint32_t(k));
        });
        size_ += keys.size();
    }

    // Room for `count` keys in all without growing. The table is kept at most 2/3 full, so
    // that probes stay short, and its size is not rounded to a power of two: with millions of
    // keys that would waste up to half of it.
    void reserve(std::size_t count) {
        const std::size_t needed = count + count / 2;
        if (needed > slots_.size()) grow(std::max(needed, 2 * slots_.size()));
    }
    std::size_t size() const { return size_; }

private:
    struct Slot {
        std::uint64_t key = kEmpty;
        std::uint32_t value = 0;
    };

    std::size_t slot_of(std::uint64_t key) const {
        // Fibonacci hashing (key times 2^64 / golden ratio spreads neighbouring grid positions
        // over the whole table), its top 32 bits scaled to the table size (Lemire's range
        // reduction; tables stay far below 2^32 slots).
        const std::uint64_t h = (key * 0x9e3779b97f4a7c15ull) >> 32;
        return std::size_t((h * slots_.size()) >> 32);
    }
    std::size_t next(std::size_t i) const { return i + 1 == slots_.size() ? 0 : i + 1; }

    // Safe from many threads at once, for distinct keys.
    void claim(std::uint64_t key, std::uint32_t value) {
        for (std::size_t i = slot_of(key);; i = next(i)) {
            std::uint64_t expected = kEmpty;
            if (std::atomic_ref<std::uint64_t>(slots_[i].key).compare_exchange_strong(expected, key)) {
                slots_[i].value = value;
                return;
            }
        }
    }

    void grow(std::size_t slots) {
        std::vector<Slot> old = std::move(slots_);
        slots_.assign(std::max<std::size_t>(slots, 1024), Slot{});
        parallel_for(old.size(), 4096, [&](std::size_t begin, std::size_t end) {
            for (std::size_t i = begin; i < end; ++i)
                if (old[i].key != kEmpty) claim(old[i].key, old[i].value);
        });
    }

    std::vector<Slot> slots_;
    std::size_t size_ = 0;
};

}  // namespace vkadf
