// Small helpers of the io tests: the message of an expected exception, substring checks.
#pragma once

#include <exception>
#include <functional>
#include <string>

namespace anamorph::test {

// The what() of the E that f throws; "WRONG TYPE: …" for another exception, "NO EXCEPTION" for none.
template <class E>
std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("WRONG TYPE: ") + e.what();
  }
  return "NO EXCEPTION";
}

inline bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

}  // namespace anamorph::test
