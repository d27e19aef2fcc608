#pragma once
// The one error a config load throws: every message names the file, the key (when there is one)
// and the reason, e.g. "configs/x.yaml: control.rate_hz: 5000 is out of range [50, 1000] Hz", so
// cmnd can print it as its one-line usage error (docs/DESIGN.md §5, §6.1: exit code 2).

#include <stdexcept>
#include <string>

namespace cmn {

class ConfigError : public std::runtime_error {
 public:
  // `key` is the dotted path, empty for errors about the whole file (unreadable, bad YAML).
  ConfigError(std::string file, std::string key, std::string reason)
      : std::runtime_error(compose(file, key, reason)),
        file_(std::move(file)),
        key_(std::move(key)),
        reason_(std::move(reason)) {}

  const std::string& file() const { return file_; }
  const std::string& key() const { return key_; }
  const std::string& reason() const { return reason_; }

 private:
  static std::string compose(const std::string& file, const std::string& key,
                             const std::string& reason) {
    return key.empty() ? file + ": " + reason : file + ": " + key + ": " + reason;
  }

  std::string file_;
  std::string key_;
  std::string reason_;
};

}  // namespace cmn
