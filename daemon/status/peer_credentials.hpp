#pragma once
// Who is at the other end of a Unix socket, and whether they may move the robot. Motion commands
// are for root, the daemon's own user, and members of one configured group (docs/DESIGN.md §6.4);
// reading status is for anyone who can open the socket (its file mode decides that).
//
// Used on the status thread, once per accepted connection.

#include <sys/types.h>

#include <optional>
#include <string>
#include <vector>

namespace cmn::status {

struct PeerCredentials {
  pid_t pid = 0;
  uid_t uid = 0;
  gid_t gid = 0;
  std::vector<gid_t> groups;  // supplementary groups, as far as they could be learned
};

// The peer's credentials as of its connect(): SO_PEERCRED for pid, uid and gid; the supplementary
// groups from SO_PEERGROUPS (the process's real groups, Linux >= 4.13), else from the group
// database for the uid's name (getgrouplist). Nullopt when SO_PEERCRED fails.
std::optional<PeerCredentials> peer_credentials(int fd);

// The gid of a group name; nullopt when there is no such group.
std::optional<gid_t> lookup_group(const std::string& name);

class MotionPolicy {
 public:
  // `group`: the gid whose members may send motion commands (none: only root and own_uid).
  MotionPolicy(std::optional<gid_t> group, uid_t own_uid) : group_(group), own_uid_(own_uid) {}

  bool allows(const PeerCredentials& peer) const;

 private:
  std::optional<gid_t> group_;
  uid_t own_uid_;
};

}  // namespace cmn::status
