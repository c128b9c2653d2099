#include <parallel/InProcessCluster.h>

#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace parallel {

namespace {

// Collectives use tags below 0, which post() and receive() refuse, so they
// never match the caller's messages.
constexpr int tagBroadcast = -1;
constexpr int tagGather = -2;

struct Message {
  int tag = 0;
  std::vector<std::byte> data;
};

struct Cluster {
  Cluster(int n, std::chrono::milliseconds timeout)
      : ranks(n), receiveTimeout(timeout), boxes(std::size_t(n) * std::size_t(n)), arrived(std::size_t(n)),
        finished(std::size_t(n), false) {}

  std::deque<Message>& box(int from, int to) { return boxes[std::size_t(from) * std::size_t(ranks) + std::size_t(to)]; }

  // Ends the run (under the lock): the first failure is the one run() rethrows.
  void stop(std::exception_ptr failure) {
    if (!firstFailure) {
      firstFailure = std::move(failure);
    }
    stopped = true;
    for (auto& cv : arrived) {
      cv.notify_all();
    }
  }

  const int ranks;
  const std::chrono::milliseconds receiveTimeout;
  std::mutex mutex;
  std::vector<std::deque<Message>> boxes;       // boxes[from * ranks + to]
  std::vector<std::condition_variable> arrived; // per receiving rank
  std::vector<bool> finished;                   // the rank's body has returned
  bool stopped = false;
  std::exception_ptr firstFailure;
};

class InProcessCommunicator final : public Communicator {
public:
  InProcessCommunicator(Cluster& cluster, int rank) : cluster_(cluster), rank_(rank) {}

  int rank() const override { return rank_; }
  int size() const override { return cluster_.ranks; }

  void post(int to, int tag, std::vector<std::byte> data) override {
    checkPeer(to, "post to");
    checkTag(tag);
    send(to, tag, std::move(data));
  }

  std::vector<std::byte> receive(int from, int tag) override {
    checkPeer(from, "receive from");
    checkTag(tag);
    return take(from, tag);
  }

  void flush() override {
    const std::lock_guard lock(cluster_.mutex);
    throwIfStopped();
  }

  void broadcast(std::vector<std::byte>& data, int root) override {
    checkPeer(root, "broadcast from");
    if (rank_ == root) {
      for (int r = 0; r < size(); ++r) {
        if (r != root) {
          send(r, tagBroadcast, data);
        }
      }
    } else {
      data = take(root, tagBroadcast);
    }
  }

  std::vector<std::vector<std::byte>> gather(std::vector<std::byte> mine, int root) override {
    checkPeer(root, "gather to");
    std::vector<std::vector<std::byte>> all;
    if (rank_ != root) {
      send(root, tagGather, std::move(mine));
      return all;
    }
    all.resize(std::size_t(size()));
    all[std::size_t(root)] = std::move(mine);
    for (int r = 0; r < size(); ++r) {
      if (r != root) {
        all[std::size_t(r)] = take(r, tagGather);
      }
    }
    return all;
  }

  bool allOk(bool mine) override {
    const std::vector<std::byte> flag{mine ? std::byte{1} : std::byte{0}};
    auto all = gather(flag, 0);
    std::vector<std::byte> result{std::byte{1}};
    for (const auto& f : all) {
      result[0] = f.size() == 1 && f[0] == std::byte{1} ? result[0] : std::byte{0};
    }
    broadcastInternal(result);
    return result[0] == std::byte{1};
  }

  void barrier() override { (void)allOk(true); }

  [[noreturn]] void abort(int code) override {
    const ClusterAborted aborted(code, "rank " + std::to_string(rank_) + " aborted the run with code " +
                                           std::to_string(code));
    {
      const std::lock_guard lock(cluster_.mutex);
      cluster_.stop(std::make_exception_ptr(aborted));
    }
    throw aborted;
  }

private:
  void checkPeer(int peer, const char* what) const {
    if (peer < 0 || peer >= size()) {
      throw CommunicatorError("rank " + std::to_string(rank_) + ": " + what + " rank " + std::to_string(peer) + " of " +
                              std::to_string(size()));
    }
  }
  void checkTag(int tag) const {
    if (tag < 0 || tag > tags::maxTag) {
      throw CommunicatorError("rank " + std::to_string(rank_) + ": tag " + std::to_string(tag) + " outside 0-" +
                              std::to_string(tags::maxTag));
    }
  }
  void throwIfStopped() const {
    if (cluster_.stopped) {
      throw ClusterAborted(-1, "rank " + std::to_string(rank_) + ": the run was ended by another rank");
    }
  }

  void broadcastInternal(std::vector<std::byte>& data) {
    if (rank_ == 0) {
      for (int r = 1; r < size(); ++r) {
        send(r, tagBroadcast, data);
      }
    } else {
      data = take(0, tagBroadcast);
    }
  }

  void send(int to, int tag, std::vector<std::byte> data) {
    if (data.size() > maxMessageBytes) {
      throw CommunicatorError("rank " + std::to_string(rank_) + ": a message of " + std::to_string(data.size()) +
                              " bytes is over the 2 GiB limit");
    }
    const std::lock_guard lock(cluster_.mutex);
    throwIfStopped();
    cluster_.box(rank_, to).push_back({tag, std::move(data)});
    cluster_.arrived[std::size_t(to)].notify_all();
  }

  std::vector<std::byte> take(int from, int tag) {
    std::unique_lock lock(cluster_.mutex);
    const auto deadline = std::chrono::steady_clock::now() + cluster_.receiveTimeout;
    auto& box = cluster_.box(from, rank_);
    for (;;) {
      throwIfStopped();
      for (auto it = box.begin(); it != box.end(); ++it) {
        if (it->tag == tag) {
          std::vector<std::byte> data = std::move(it->data);
          box.erase(it);
          return data;
        }
      }
      const std::string what = "rank " + std::to_string(rank_) + ": no message from rank " + std::to_string(from) +
                               " with tag " + std::to_string(tag);
      if (cluster_.finished[std::size_t(from)]) {
        throw CommunicatorError(what + ", which has returned");
      }
      if (cluster_.arrived[std::size_t(rank_)].wait_until(lock, deadline) == std::cv_status::timeout) {
        throw CommunicatorError(what + " within " + std::to_string(cluster_.receiveTimeout.count()) + " ms");
      }
    }
  }

  Cluster& cluster_;
  const int rank_;
};

} // namespace

void InProcessCluster::run(int n, const std::function<void(Communicator&)>& body,
                           std::chrono::milliseconds receiveTimeout) {
  if (n < 1) {
    throw std::invalid_argument("InProcessCluster::run needs at least one rank, got " + std::to_string(n));
  }
  Cluster cluster(n, receiveTimeout);
  std::vector<std::thread> threads;
  threads.reserve(std::size_t(n));
  const auto rankMain = [&cluster, &body](int r) {
    InProcessCommunicator comm(cluster, r);
    try {
      body(comm);
    } catch (...) {
      const std::lock_guard lock(cluster.mutex);
      cluster.stop(std::current_exception());
    }
    const std::lock_guard lock(cluster.mutex);
    cluster.finished[std::size_t(r)] = true;
    for (auto& cv : cluster.arrived) {
      cv.notify_all(); // a rank waiting for this one learns it has returned
    }
  };
  try {
    for (int r = 0; r < n; ++r) {
      threads.emplace_back(rankMain, r);
    }
  } catch (...) { // no thread for a rank: end the others, then report
    {
      const std::lock_guard lock(cluster.mutex);
      cluster.stop(std::current_exception());
    }
    for (auto& t : threads) {
      t.join();
    }
    throw;
  }
  for (auto& t : threads) {
    t.join();
  }
  if (cluster.firstFailure) {
    std::rethrow_exception(cluster.firstFailure);
  }
}

} // namespace parallel
