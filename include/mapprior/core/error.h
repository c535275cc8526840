#pragma once
// Library errors. Messages name the file, the field and the fix; the CLI maps kinds to exit codes.
//
//   throw InputError(path + ": LineString has 1 point, need at least 2");
//   try { ... } catch (const Error& e) { return e.exit_code(); }
#include <stdexcept>
#include <string>

namespace mapprior {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
  // Process exit code for this kind of error (see tools/mapprior/main.cpp).
  virtual int exit_code() const { return 1; }
};

// Bad input: a malformed file, a wrong size, a missing path, a bad option value.
class InputError : public Error {
 public:
  using Error::Error;
  int exit_code() const override { return 3; }
};

// Output could not be written: unwritable directory, full disk.
class OutputError : public Error {
 public:
  using Error::Error;
  int exit_code() const override { return 4; }
};

// A model file or config that is missing, corrupt or inconsistent.
class ModelError : public Error {
 public:
  using Error::Error;
  int exit_code() const override { return 5; }
};

// The user interrupted the work (Ctrl-C) after state was saved.
class Interrupted : public Error {
 public:
  using Error::Error;
  int exit_code() const override { return 130; }
};

}  // namespace mapprior
