// Asking the kernel for transparent huge pages on a large buffer that is about to be filled.
//
// On Linux a fresh anonymous page costs a page fault when it is first written: for the hundreds of
// megabytes a reader fills (a 1M-splat SH degree 3 cloud is 236 MB) the faults cost more than the
// decoding itself. madvise(MADV_HUGEPAGE) lets the kernel back the buffer's 2 MiB-aligned interior
// with huge pages, one fault per 2 MiB instead of per 4 KiB. It is advice: where the kernel does not
// have transparent huge pages (or they are off) nothing changes, and the data is the same either way.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>

namespace anamorph::detail {

// Advises huge pages for the whole 2 MiB blocks inside [data, data + bytes); buffers under 4 MiB
// are left alone (too small to hold a huge page worth it). Safe on any pointer, a no-op off Linux.
void advise_huge_pages(void* data, size_t bytes);

// An uninitialised byte buffer for data about to be written once: from 4 MiB up it is allocated
// 2 MiB-aligned and rounded up to whole huge pages, and advised, so that all of it can be huge pages.
// (A plain new[] of 4 MiB holds at most one aligned 2 MiB block.) Pages never written cost nothing.
class ByteBuffer {
 public:
  ByteBuffer() = default;
  explicit ByteBuffer(size_t size);
  uint8_t* data() { return data_.get(); }
  const uint8_t* data() const { return data_.get(); }
  size_t size() const { return size_; }

 private:
  struct Free {
    void operator()(uint8_t* p) const;
  };
  std::unique_ptr<uint8_t, Free> data_;
  size_t size_ = 0;
};

}  // namespace anamorph::detail
