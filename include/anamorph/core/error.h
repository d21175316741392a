// Error hierarchy of libanamorph. Library code throws these; apps catch them at main, print one line
// and exit non-zero. The message names the violated condition and the offending value or file.
#pragma once

#include <stdexcept>
#include <string>

namespace anamorph {

// Base of every error the library reports to its user.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A value given by the user is out of its domain (σ = 0, image size 0, NaN coordinates, ...).
class InputError : public Error {
 public:
  using Error::Error;
};

// A file could not be opened, read or written.
class IoError : public Error {
 public:
  using Error::Error;
};

// A file was read but its content is malformed (truncated, lying header, unknown format, ...).
class FormatError : public IoError {
 public:
  using IoError::IoError;
};

}  // namespace anamorph
