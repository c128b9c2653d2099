#pragma once
// RankGroup: some ranks of a communicator as a communicator of their own
// (hybrid's groups, and their leaders), numbered 0.. in the order given.
// Point-to-point messages go through the parent with the ranks translated;
// the collectives are built from them (tags::rankGroupBegin), so a group's
// collective never involves, nor waits for, a rank outside it. A compositor
// runs on a group as on any communicator; its trace then names group ranks,
// which globalPeers() turns back into the parent's.
//
// Only a member may make one (its rank in the parent is one of `members`);
// it belongs to that rank's thread, as the parent does.

#include <parallel/Communicator.h>
#include <parallel/Trace.h>

#include <vector>

namespace parallel {

class RankGroup final : public Communicator {
public:
  // `members`: distinct ranks of `parent`, this rank among them. Throws
  // CommunicatorError otherwise (a programming error, the same on every rank).
  RankGroup(Communicator& parent, std::vector<int> members);

  int rank() const override { return rank_; }
  int size() const override { return int(members_.size()); }
  int localRank() const override { return parent_.localRank(); }
  int parentRank(int groupRank) const { return members_.at(std::size_t(groupRank)); }

  void post(int to, int tag, std::vector<std::byte> data) override;
  std::vector<std::byte> receive(int from, int tag) override;
  void flush() override { parent_.flush(); }

  void broadcast(std::vector<std::byte>& data, int root) override;
  std::vector<std::vector<std::byte>> gather(std::vector<std::byte> mine, int root) override;
  bool allOk(bool mine) override;
  void barrier() override { (void)allOk(true); }
  [[noreturn]] void abort(int code) override; // the whole run, as the parent's

  // The send and receive events of trace.events[from..] name group ranks:
  // make them name the parent's.
  void globalPeers(Trace& trace, std::size_t from) const;

private:
  Communicator& parent_;
  std::vector<int> members_;
  int rank_ = -1;
};

} // namespace parallel
