// common/heap.hpp: after retain_freed_memory, a block of a few MiB comes from the heap (not its
// own mmap) and freeing it gives nothing back to the system (the heap does not shrink).
#include <catch2/catch.hpp>

#include <cstdlib>

#include "common/heap.hpp"

#if defined(__GLIBC__) && !defined(__SANITIZE_ADDRESS__)
#include <malloc.h>

TEST_CASE("retain_freed_memory keeps a freed 8 MiB block in the heap", "[cli][heap]") {
  adfield::retain_freed_memory();
  const struct mallinfo2 before = mallinfo2();
  constexpr size_t kSize = size_t{8} << 20;
  auto* p = static_cast<volatile char*>(std::malloc(kSize));
  REQUIRE(p != nullptr);
  p[0] = 1;
  p[kSize - 1] = 1;
  const struct mallinfo2 held = mallinfo2();
  // glibc's default (a 128 KiB threshold that grows only as mmapped blocks are freed) would map
  // a fresh 8 MiB block on its own.
  CHECK(held.hblkhd == before.hblkhd);
  CHECK(held.arena >= before.arena + kSize);
  std::free(const_cast<char*>(p));
  const struct mallinfo2 after = mallinfo2();
  CHECK(after.arena == held.arena);  // not trimmed
  CHECK(after.fordblks >= kSize);    // the block is free memory of the heap
}
#else
TEST_CASE("retain_freed_memory is a no-op without glibc's allocator", "[cli][heap]") {
  adfield::retain_freed_memory();
  void* p = std::malloc(1024);
  CHECK(p != nullptr);
  std::free(p);
}
#endif
