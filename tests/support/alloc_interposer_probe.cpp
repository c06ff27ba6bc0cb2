// voxtrav-alloc-probe: a known allocation pattern for tests of the allocation interposer
// (alloc_interposer.cpp, LD_PRELOAD). Three named threads, each warmed up once before arming:
//   vt-leak    every round: malloc, calloc, realloc, posix_memalign, aligned_alloc, memalign,
//              new, new[], aligned new, nothrow new, aligned nothrow new[] (2 + 1 + 1 + 3 + 5
//              counted per function kind: malloc 1, calloc 1, realloc 1, memalign 3, new 5)
//   vt-quiet   every round: work that allocates nothing
//   take-cdr   every round: one eprosima::fastcdr::FastBuffer::reserve (a malloc inside
//              libfastcdr: Fast DDS-attributed)
// The probe arms the interposer itself (raise(SIGUSR1)), runs ROUNDS rounds on every thread, then
// freezes it (raise(SIGUSR2)) and exits, so the report must hold exactly these counts (the
// interposer test checks them): vt-leak ROUNDS x the list above, vt-quiet and the main thread 0,
// take-cdr ROUNDS fastdds and 0 voxtrav.
//   voxtrav-alloc-probe [ROUNDS]      (default 10)
#include <malloc.h>
#include <pthread.h>
#include <signal.h>

#include <fastcdr/FastBuffer.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <thread>

namespace {

std::atomic<int> g_go{0};
std::atomic<int> g_done{0};

// Keeps the compiler from removing an allocation whose result is unused.
template <typename T>
T* Escape(T* p) {
  asm volatile("" : : "r"(p) : "memory");
  return p;
}

void LeakRound() {
  void* a = Escape(std::malloc(64));
  void* b = Escape(std::calloc(4, 16));
  a = Escape(std::realloc(a, 4096));
  void* c = nullptr;
  if (posix_memalign(&c, 64, 128) != 0) std::abort();
  Escape(c);
  void* d = Escape(std::aligned_alloc(64, 128));
  void* e = Escape(memalign(64, 128));
  std::free(a);
  std::free(b);
  std::free(c);
  std::free(d);
  std::free(e);
  int* n1 = Escape(new int(1));
  int* n2 = Escape(new int[8]);
  struct alignas(64) Wide {
    char bytes[64];
  };
  Wide* n3 = Escape(new Wide());
  int* n4 = Escape(new (std::nothrow) int(2));
  Wide* n5 = Escape(new (std::nothrow) Wide[2]);
  delete n1;
  delete[] n2;
  delete n3;
  delete n4;
  delete[] n5;
}

volatile unsigned g_sink = 0;
void QuietRound() {
  char buf[256];
  for (unsigned i = 0; i < sizeof(buf); ++i) buf[i] = static_cast<char>(i * 7u);
  unsigned s = 0;
  for (char c : buf) s += static_cast<unsigned char>(c);
  g_sink = s;
}

void CdrRound() {
  eprosima::fastcdr::FastBuffer buffer;
  if (!buffer.reserve(1024)) std::abort();
}

void Worker(const char* name, void (*round)(), int rounds) {
  pthread_setname_np(pthread_self(), name);
  round();  // warm-up, before arming
  g_done.fetch_add(1);
  while (g_go.load() == 0) std::this_thread::yield();
  for (int r = 0; r < rounds; ++r) round();
  g_done.fetch_add(1);
}

}  // namespace

int main(int argc, char** argv) {
  const int rounds = argc > 1 ? std::atoi(argv[1]) : 10;
  struct sigaction current {};
  sigaction(SIGUSR1, nullptr, &current);
  if (current.sa_handler == SIG_DFL) {
    std::fprintf(stderr, "voxtrav-alloc-probe: run it with LD_PRELOAD=libvoxtrav_alloc_interposer.so\n");
    return 2;
  }
  std::thread leak(Worker, "vt-leak", &LeakRound, rounds);
  std::thread quiet(Worker, "vt-quiet", &QuietRound, rounds);
  std::thread cdr(Worker, "take-cdr", &CdrRound, rounds);
  while (g_done.load() != 3) std::this_thread::yield();
  raise(SIGUSR1);
  g_go.store(1);
  while (g_done.load() != 6) std::this_thread::yield();
  raise(SIGUSR2);
  leak.join();
  quiet.join();
  cdr.join();
  std::printf("voxtrav-alloc-probe: %d rounds\n", rounds);
  return 0;
}
