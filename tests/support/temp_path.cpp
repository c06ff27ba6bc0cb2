#include "temp_path.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <system_error>

namespace voxtrav::test {
namespace {

// Owns the private directory; the destructor runs at normal process exit.
class ProcessTempDir {
 public:
  ProcessTempDir() {
    const char* base = std::getenv("TMPDIR");
    std::string tmpl = std::string(base != nullptr && base[0] != '\0' ? base : "/tmp") + "/voxtrav_test_XXXXXX";
    if (mkdtemp(tmpl.data()) == nullptr) {
      std::perror("voxtrav::test::TempPath: mkdtemp");
      std::abort();
    }
    dir_ = tmpl;
  }
  ~ProcessTempDir() {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  ProcessTempDir(const ProcessTempDir&) = delete;
  ProcessTempDir& operator=(const ProcessTempDir&) = delete;
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
};

}  // namespace

std::string TempPath(const std::string& name) {
  if (name.empty() || name.find('/') != std::string::npos) {
    throw std::invalid_argument("TempPath: '" + name + "' is not a plain file name");
  }
  static const ProcessTempDir dir;
  return dir.dir() + "/" + name;
}

}  // namespace voxtrav::test
