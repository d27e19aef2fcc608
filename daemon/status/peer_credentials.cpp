#include "daemon/status/peer_credentials.hpp"

#include <grp.h>
#include <pwd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>

namespace cmn::status {

namespace {

constexpr int kMaxGroups = 1024;

std::optional<std::vector<gid_t>> groups_from_socket(int fd) {
#ifdef SO_PEERGROUPS
  std::vector<gid_t> groups(64);
  for (int attempt = 0; attempt < 2; ++attempt) {
    auto len = static_cast<socklen_t>(groups.size() * sizeof(gid_t));
    if (::getsockopt(fd, SOL_SOCKET, SO_PEERGROUPS, groups.data(), &len) == 0) {
      groups.resize(len / sizeof(gid_t));
      return groups;
    }
    // ERANGE: len now holds the size needed.
    if (errno != ERANGE || len / sizeof(gid_t) > kMaxGroups) return std::nullopt;
    groups.resize(len / sizeof(gid_t));
  }
#else
  (void)fd;
#endif
  return std::nullopt;
}

std::vector<gid_t> groups_from_database(uid_t uid, gid_t gid) {
  std::vector<char> buf(16384);
  passwd pw{};
  passwd* found = nullptr;
  if (::getpwuid_r(uid, &pw, buf.data(), buf.size(), &found) != 0 || found == nullptr) return {};
  std::vector<gid_t> groups(kMaxGroups);
  int n = kMaxGroups;
  if (::getgrouplist(pw.pw_name, gid, groups.data(), &n) < 0) return {};
  groups.resize(static_cast<std::size_t>(n));
  return groups;
}

}  // namespace

std::optional<PeerCredentials> peer_credentials(int fd) {
  ucred cred{};
  socklen_t len = sizeof cred;
  if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cred, &len) != 0 || len != sizeof cred) return std::nullopt;
  PeerCredentials peer{cred.pid, cred.uid, cred.gid, {}};
  if (auto groups = groups_from_socket(fd)) peer.groups = std::move(*groups);
  else peer.groups = groups_from_database(cred.uid, cred.gid);
  return peer;
}

std::optional<gid_t> lookup_group(const std::string& name) {
  std::vector<char> buf(16384);
  group gr{};
  group* found = nullptr;
  if (::getgrnam_r(name.c_str(), &gr, buf.data(), buf.size(), &found) != 0 || found == nullptr) return std::nullopt;
  return gr.gr_gid;
}

bool MotionPolicy::allows(const PeerCredentials& peer) const {
  if (peer.uid == 0 || peer.uid == own_uid_) return true;
  if (!group_) return false;
  return peer.gid == *group_ || std::find(peer.groups.begin(), peer.groups.end(), *group_) != peer.groups.end();
}

}  // namespace cmn::status
