// @brief The one exception type for bad input: it names the file and the field at fault.
//
// Library code never terminates the application; the command-line tool turns this into a
// message and a non-zero exit code.
#pragma once

#include <stdexcept>
#include <string>

namespace vs {

class InputError : public std::runtime_error {
 public:
  // `file` is the scene or data file ("<command line>" for flags); `field` is the dotted scene
  // path ("render.width") or a header field ("sizes"), empty when the whole file is at fault.
  InputError(std::string file, std::string field, const std::string& message)
      : std::runtime_error(format(file, field, message)),
        file_(std::move(file)),
        field_(std::move(field)),
        message_(message) {}

  const std::string& file() const { return file_; }
  const std::string& field() const { return field_; }
  const std::string& message() const { return message_; }

 private:
  static std::string format(const std::string& file, const std::string& field,
                            const std::string& message) {
    std::string out = file.empty() ? std::string("<input>") : file;
    if (!field.empty()) out += ": " + field;
    return out + ": " + message;
  }
  std::string file_, field_, message_;
};

// A render produced a value that is not finite (NaN or infinity): a defect of the renderer, not
// of the input, so the tool reports it as an internal error and writes nothing.
class NonFiniteError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// `e` naming `file` when it names no file.
inline InputError withFile(const InputError& e, const std::string& file) {
  return e.file().empty() ? InputError(file, e.field(), e.message()) : e;
}

// Runs `f`; an InputError it throws that names no file is rethrown naming `file`. Code below
// the scene loader (camera, light space) knows the field at fault but not the scene's file.
template <class F>
auto namingFile(const std::string& file, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const InputError& e) {
    if (!e.file().empty()) throw;
    throw withFile(e, file);
  }
}

}  // namespace vs
