// A reusable buffer for per-call scratch: like std::vector, but clear() and
// resize() never touch the elements, so the hot loop pays nothing for
// re-initialising memory it is about to overwrite.
#pragma once

#include <cstddef>
#include <cstring>
#include <memory>
#include <type_traits>

namespace pare::engine {

template <class T>
class Scratch {
  static_assert(std::is_trivially_copyable_v<T>);

 public:
  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  void clear() { size_ = 0; }
  // New elements (beyond the old size) hold unspecified values.
  void resize(std::size_t n) {
    reserve(n);
    size_ = n;
  }
  void reserve(std::size_t n) {
    if (n <= cap_) return;
    std::size_t cap = cap_ ? cap_ : 16;
    while (cap < n) cap *= 2;
    std::unique_ptr<T[]> grown(new T[cap]);
    if (size_) std::memcpy(static_cast<void*>(grown.get()), data_.get(), size_ * sizeof(T));
    data_ = std::move(grown);
    cap_ = cap;
  }
  void push_back(const T& v) {
    // note: v may live in this buffer (pool_.push_back(pool_[i])), so copy it
    // before growing frees the old storage.
    const T copy = v;
    if (size_ == cap_) reserve(size_ + 1);
    data_[size_++] = copy;
  }
  T& operator[](std::size_t i) { return data_[i]; }
  const T& operator[](std::size_t i) const { return data_[i]; }
  T* data() { return data_.get(); }
  const T* data() const { return data_.get(); }
  T* begin() { return data_.get(); }
  T* end() { return data_.get() + size_; }
  const T* begin() const { return data_.get(); }
  const T* end() const { return data_.get() + size_; }
  T& front() { return data_[0]; }
  T& back() { return data_[size_ - 1]; }
  const T& front() const { return data_[0]; }
  const T& back() const { return data_[size_ - 1]; }

 private:
  std::unique_ptr<T[]> data_;
  std::size_t size_ = 0, cap_ = 0;
};

}  // namespace pare::engine
