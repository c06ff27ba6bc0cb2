// Whole-process allocation counter, loaded with LD_PRELOAD (libvoxtrav_alloc_interposer.so).
//
// Overrides malloc, calloc, realloc, reallocarray, posix_memalign, aligned_alloc, memalign, valloc,
// pvalloc and every operator new / new[] (plain, nothrow, aligned, aligned nothrow) for the whole
// process, every library and every thread, and forwards them to glibc's allocator through
// __libc_malloc and friends (no dlsym, so no bootstrap problem: the first call already works).
// free and every operator delete forward to __libc_free and are not counted.
//
// Counting is off until the process gets SIGUSR1 (arm) and stops for good at SIGUSR2 (freeze):
// both handlers only store an atomic and list the live threads through raw syscalls, so arming and
// freezing allocate nothing and never perturb the counts. While armed, each allocation is counted
// on its thread's entry in a fixed table (claimed lazily, no allocation in the hook; the name is
// read with prctl(PR_GET_NAME), a syscall) and classified by walking its call stack
// (_Unwind_Backtrace) against the module ranges listed at load (dl_iterate_phdr):
//   "fastdds"  some frame is in libfastrtps, libfastcdr or libfoonathan_memory (Fast DDS's
//              allocator): Fast DDS allocated, or called code that did. Of these, those whose
//              innermost non-runtime frame is outside Fast DDS (e.g. a generated type's
//              deserialize growing a std::vector inside DataReader::take) are counted again as
//              "via_other_code".
//   "voxtrav"  every other allocation: the program's code and every other library it calls.
// The innermost frames of a few distinct call sites per thread and class are kept for the report.
//
// At exit the report is written as JSON to $VOXTRAV_ALLOC_REPORT ("%p" in it: the pid; nothing
// without it): per thread (tid, name, whether it is the main thread, alive at arm / at freeze) the
// voxtrav and fastdds allocations by function and bytes, and the sample sites (module, offset,
// dynamic symbol if any; addr2line -e module offset resolves the rest). Threads alive at arm or freeze that never
// allocated are listed with zero counts. Re-entrant calls (the unwinder or the report allocating)
// are not counted. Not for sanitizer builds (they replace malloc themselves).
#ifndef _GNU_SOURCE
#define _GNU_SOURCE
#endif
#include <cxxabi.h>
#include <dirent.h>
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <link.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>
#include <unwind.h>

#include <algorithm>
#include <atomic>
#include <cstdarg>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <utility>

extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void __libc_free(void*);
void* __libc_memalign(std::size_t, std::size_t);
void* __libc_valloc(std::size_t);
void* __libc_pvalloc(std::size_t);
}

namespace {

// ---- configuration ------------------------------------------------------------------------------
constexpr int kMaxThreads = 1024;
constexpr int kMaxFrames = 128;     // frames walked per allocation
constexpr int kSiteFrames = 14;     // frames kept per sample site
constexpr int kMaxSites = 12;       // distinct sample sites per thread and class
constexpr int kMaxModules = 512;
constexpr int kMaxListed = 1024;    // threads listed at arm / freeze

enum Kind : int { kMalloc, kCalloc, kRealloc, kMemalign, kNew, kKinds };
const char* const kKindNames[kKinds] = {"malloc", "calloc", "realloc", "memalign", "new"};
enum Class : int { kVoxtrav, kFastdds, kClasses };
const char* const kClassNames[kClasses] = {"voxtrav", "fastdds"};
enum ModuleKind : int { kModSelf, kModRuntime, kModFastdds, kModProgram, kModOther };

// ---- state --------------------------------------------------------------------------------------
// 0: not yet armed, 1: counting, 2: frozen (the report covers [arm, freeze]).
std::atomic<int> g_state{0};
std::int64_t g_arm_ns = 0, g_freeze_ns = 0;

struct Module {
  std::uintptr_t lo, hi, base;
  ModuleKind kind;
  char name[160];
};
Module g_modules[kMaxModules];
int g_module_count = 0;

struct Site {
  std::uintptr_t key;  // innermost frame outside the allocator runtime (libc, libstdc++, ...)
  std::uint64_t count, bytes;
  int frames;
  std::uintptr_t pcs[kSiteFrames];
};

struct ThreadEntry {
  std::atomic<int> used;
  pid_t tid;
  char name[16];
  std::uint64_t count[kClasses][kKinds];
  std::uint64_t bytes[kClasses];
  std::uint64_t via_other_code;  // fastdds-class, innermost non-runtime frame outside Fast DDS
  Site sites[kClasses][kMaxSites];
  int site_count[kClasses];
  std::uint64_t sites_overflow[kClasses];
};
ThreadEntry g_threads[kMaxThreads];
std::atomic<int> g_thread_count{0};
std::atomic<std::uint64_t> g_threads_overflow{0};

struct Listed {
  pid_t tid;
  char name[16];
};
Listed g_at_arm[kMaxListed], g_at_freeze[kMaxListed];
int g_at_arm_count = 0, g_at_freeze_count = 0;

__thread ThreadEntry* t_entry __attribute__((tls_model("initial-exec"))) = nullptr;
__thread int t_depth __attribute__((tls_model("initial-exec"))) = 0;

pid_t Gettid() { return static_cast<pid_t>(syscall(SYS_gettid)); }

std::int64_t MonoNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

// ---- modules ------------------------------------------------------------------------------------
bool Contains(const char* path, const char* what) { return std::strstr(path, what) != nullptr; }

const char* Basename(const char* path) {
  const char* slash = std::strrchr(path, '/');
  return slash ? slash + 1 : path;
}

ModuleKind KindOfPath(const char* path, bool first) {
  const char* b = Basename(path);
  if (first || *path == '\0') return kModProgram;
  if (Contains(b, "voxtrav_alloc_interposer")) return kModSelf;
  if (Contains(b, "libfastrtps") || Contains(b, "libfastcdr") || Contains(b, "libfoonathan_memory")) {
    return kModFastdds;
  }
  // The allocator runtime: allocation helpers between the caller and malloc (std::string,
  // std::vector, operator new, strdup, the unwinder, the loader).
  if (std::strncmp(b, "libc.so", 7) == 0 || std::strncmp(b, "libstdc++", 9) == 0 ||
      std::strncmp(b, "libgcc_s", 8) == 0 || std::strncmp(b, "libm.so", 7) == 0 ||
      std::strncmp(b, "ld-linux", 8) == 0 || std::strncmp(b, "linux-vdso", 10) == 0 ||
      std::strncmp(b, "libpthread", 10) == 0) {
    return kModRuntime;
  }
  return kModOther;
}

int OnModule(dl_phdr_info* info, std::size_t, void* arg) {
  int* index = static_cast<int*>(arg);
  const bool first = (*index)++ == 0;
  if (g_module_count >= kMaxModules) return 0;
  std::uintptr_t lo = UINTPTR_MAX, hi = 0;
  for (int i = 0; i < info->dlpi_phnum; ++i) {
    const ElfW(Phdr)& ph = info->dlpi_phdr[i];
    if (ph.p_type != PT_LOAD) continue;
    const std::uintptr_t a = info->dlpi_addr + ph.p_vaddr;
    if (a < lo) lo = a;
    if (a + ph.p_memsz > hi) hi = a + ph.p_memsz;
  }
  if (hi == 0) return 0;
  Module& m = g_modules[g_module_count++];
  m.lo = lo;
  m.hi = hi;
  m.base = info->dlpi_addr;
  const char* name = info->dlpi_name ? info->dlpi_name : "";
  m.kind = KindOfPath(name, first);
  if (first || *name == '\0') {
    const ssize_t n = readlink("/proc/self/exe", m.name, sizeof(m.name) - 1);
    m.name[n > 0 ? n : 0] = '\0';
  } else {
    std::snprintf(m.name, sizeof(m.name), "%s", name);
  }
  return 0;
}

// The kind of the module holding `pc`. Modules loaded after start-up are found with dladdr.
ModuleKind KindOfPc(std::uintptr_t pc) {
  for (int i = 0; i < g_module_count; ++i) {
    if (pc >= g_modules[i].lo && pc < g_modules[i].hi) return g_modules[i].kind;
  }
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(pc), &info) != 0 && info.dli_fname != nullptr) {
    return KindOfPath(info.dli_fname, false);
  }
  return kModOther;
}

// ---- threads listed from /proc (async-signal-safe: raw syscalls, static buffers) -----------------
struct LinuxDirent64 {
  std::uint64_t d_ino;
  std::int64_t d_off;
  unsigned short d_reclen;
  unsigned char d_type;
  char d_name[1];
};

void ReadComm(pid_t tid, char* name) {
  char path[64] = "/proc/self/task/";
  // itoa without stdio (signal handler).
  char digits[16];
  int n = 0;
  for (unsigned v = static_cast<unsigned>(tid); v != 0 || n == 0; v /= 10) digits[n++] = static_cast<char>('0' + v % 10);
  std::size_t len = std::strlen(path);
  while (n > 0) path[len++] = digits[--n];
  std::memcpy(path + len, "/comm", 6);
  name[0] = '\0';
  const int fd = static_cast<int>(syscall(SYS_openat, AT_FDCWD, path, O_RDONLY | O_CLOEXEC));
  if (fd < 0) return;
  const ssize_t r = read(fd, name, 15);
  close(fd);
  int end = r > 0 ? static_cast<int>(r) : 0;
  while (end > 0 && name[end - 1] == '\n') --end;
  name[end] = '\0';
}

int ListThreads(Listed* out) {
  static char buf[8192];
  int count = 0;
  const int fd = static_cast<int>(
      syscall(SYS_openat, AT_FDCWD, "/proc/self/task", O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (fd < 0) return 0;
  for (;;) {
    const long n = syscall(SYS_getdents64, fd, buf, sizeof(buf));
    if (n <= 0) break;
    for (long off = 0; off < n;) {
      const auto* d = reinterpret_cast<const LinuxDirent64*>(buf + off);
      off += d->d_reclen;
      if (d->d_name[0] < '0' || d->d_name[0] > '9' || count >= kMaxListed) continue;
      pid_t tid = 0;
      for (const char* c = d->d_name; *c >= '0' && *c <= '9'; ++c) tid = tid * 10 + (*c - '0');
      out[count].tid = tid;
      ReadComm(tid, out[count].name);
      ++count;
    }
  }
  close(fd);
  return count;
}

void OnArm(int) {
  const int saved = errno;
  int expected = 0;
  if (g_state.load() == 0) {
    g_at_arm_count = ListThreads(g_at_arm);
    g_arm_ns = MonoNs();
    g_state.compare_exchange_strong(expected, 1);
  }
  errno = saved;
}

void OnFreeze(int) {
  const int saved = errno;
  int expected = 1;
  if (g_state.compare_exchange_strong(expected, 2)) {
    g_freeze_ns = MonoNs();
    g_at_freeze_count = ListThreads(g_at_freeze);
  }
  errno = saved;
}

// ---- the hook -----------------------------------------------------------------------------------
struct Walk {
  std::uintptr_t pcs[kMaxFrames];
  int n;
};

_Unwind_Reason_Code OnFrame(_Unwind_Context* ctx, void* arg) {
  Walk* w = static_cast<Walk*>(arg);
  if (w->n >= kMaxFrames) return _URC_END_OF_STACK;
  const std::uintptr_t ip = _Unwind_GetIP(ctx);
  if (ip == 0) return _URC_END_OF_STACK;
  w->pcs[w->n++] = ip;
  return _URC_NO_REASON;
}

ThreadEntry* Entry() {
  if (t_entry != nullptr) return t_entry;
  const int i = g_thread_count.fetch_add(1);
  if (i >= kMaxThreads) {
    g_threads_overflow.fetch_add(1);
    return nullptr;
  }
  ThreadEntry* e = &g_threads[i];
  e->tid = Gettid();
  e->used.store(1, std::memory_order_release);
  t_entry = e;
  return e;
}

void RecordSite(ThreadEntry* e, int cls, const Walk& w, int first, std::size_t bytes) {
  const std::uintptr_t key = first < w.n ? w.pcs[first] : 0;
  for (int s = 0; s < e->site_count[cls]; ++s) {
    Site& site = e->sites[cls][s];
    if (site.key == key) {
      ++site.count;
      site.bytes += bytes;
      return;
    }
  }
  if (e->site_count[cls] >= kMaxSites) {
    ++e->sites_overflow[cls];
    return;
  }
  Site& site = e->sites[cls][e->site_count[cls]];
  site.key = key;
  site.count = 1;
  site.bytes = bytes;
  // Keep the frames from the first one outside this library (the caller of malloc / new).
  int start = 0;
  while (start < w.n && KindOfPc(w.pcs[start]) == kModSelf) ++start;
  site.frames = 0;
  for (int i = start; i < w.n && site.frames < kSiteFrames; ++i) site.pcs[site.frames++] = w.pcs[i];
  ++e->site_count[cls];
}

void Record(Kind kind, std::size_t bytes) {
  ThreadEntry* e = Entry();
  if (e == nullptr) return;
  prctl(PR_GET_NAME, e->name, 0, 0, 0);  // the name now (set after the thread started)
  Walk w;
  w.n = 0;
  _Unwind_Backtrace(&OnFrame, &w);
  bool fastdds = false;
  int first = -1;  // innermost frame outside this library and the allocator runtime
  ModuleKind first_kind = kModOther;
  for (int i = 0; i < w.n; ++i) {
    const ModuleKind k = KindOfPc(w.pcs[i]);
    if (k == kModFastdds) fastdds = true;
    if (first < 0 && k != kModSelf && k != kModRuntime) {
      first = i;
      first_kind = k;
    }
  }
  const int cls = fastdds ? kFastdds : kVoxtrav;
  ++e->count[cls][kind];
  e->bytes[cls] += bytes;
  if (fastdds && first_kind != kModFastdds) ++e->via_other_code;
  RecordSite(e, cls, w, first < 0 ? 0 : first, bytes);
}

inline void Note(Kind kind, std::size_t bytes) {
  if (g_state.load(std::memory_order_relaxed) != 1) return;
  if (t_depth != 0) return;  // the unwinder or dladdr allocating under the hook
  ++t_depth;
  Record(kind, bytes);
  --t_depth;
}

void* Aligned(std::size_t align, std::size_t size) { return __libc_memalign(align, size); }

// ---- the report (at exit, after the freeze) -----------------------------------------------------
struct Out {
  int fd = -1;
  char buf[1 << 16];
  std::size_t len = 0;
  void Flush() {
    std::size_t off = 0;
    while (off < len) {
      const ssize_t n = write(fd, buf + off, len - off);
      if (n <= 0) break;
      off += static_cast<std::size_t>(n);
    }
    len = 0;
  }
  void Printf(const char* fmt, ...) __attribute__((format(printf, 2, 3))) {
    if (len > sizeof(buf) - 4096) Flush();
    va_list ap;
    va_start(ap, fmt);
    const int n = std::vsnprintf(buf + len, sizeof(buf) - len, fmt, ap);
    va_end(ap);
    if (n > 0) len += std::min(static_cast<std::size_t>(n), sizeof(buf) - len - 1);
  }
  void String(const char* s) {
    Printf("\"");
    for (; *s; ++s) {
      const unsigned char c = static_cast<unsigned char>(*s);
      if (c == '"' || c == '\\') {
        Printf("\\%c", c);
      } else if (c < 0x20) {
        Printf("\\u%04x", c);
      } else {
        Printf("%c", c);
      }
    }
    Printf("\"");
  }
};
Out g_out;

const Module* ModuleOf(std::uintptr_t pc) {
  for (int i = 0; i < g_module_count; ++i) {
    if (pc >= g_modules[i].lo && pc < g_modules[i].hi) return &g_modules[i];
  }
  return nullptr;
}

void WriteFrame(std::uintptr_t pc) {
  Out& o = g_out;
  const std::uintptr_t at = pc - 1;  // inside the call instruction
  Dl_info info{};
  const bool found = dladdr(reinterpret_cast<void*>(at), &info) != 0;
  const Module* m = ModuleOf(at);
  const char* module = m ? m->name : (found && info.dli_fname ? info.dli_fname : "?");
  const std::uintptr_t base = m ? m->base : (found ? reinterpret_cast<std::uintptr_t>(info.dli_fbase) : 0);
  o.Printf("{\"module\":");
  o.String(module);
  o.Printf(",\"offset\":\"0x%lx\"", static_cast<unsigned long>(at - base));
  if (found && info.dli_sname != nullptr) {
    int status = -1;
    char* demangled = abi::__cxa_demangle(info.dli_sname, nullptr, nullptr, &status);
    o.Printf(",\"symbol\":");
    o.String(status == 0 && demangled ? demangled : info.dli_sname);
    std::free(demangled);
  }
  o.Printf("}");
}

void WriteCounts(const ThreadEntry* e, int cls) {
  Out& o = g_out;
  std::uint64_t total = 0;
  if (e) {
    for (int k = 0; k < kKinds; ++k) total += e->count[cls][k];
  }
  o.Printf("\"%s\":{\"allocations\":%llu,\"bytes\":%llu", kClassNames[cls],
           static_cast<unsigned long long>(total),
           static_cast<unsigned long long>(e ? e->bytes[cls] : 0));
  for (int k = 0; k < kKinds; ++k) {
    o.Printf(",\"%s\":%llu", kKindNames[k], static_cast<unsigned long long>(e ? e->count[cls][k] : 0));
  }
  if (cls == kFastdds) {
    o.Printf(",\"via_other_code\":%llu", static_cast<unsigned long long>(e ? e->via_other_code : 0));
  }
  o.Printf(",\"sites\":[");
  const int n = e ? e->site_count[cls] : 0;
  for (int s = 0; s < n; ++s) {
    const Site& site = e->sites[cls][s];
    o.Printf("%s{\"count\":%llu,\"bytes\":%llu,\"frames\":[", s ? "," : "",
             static_cast<unsigned long long>(site.count), static_cast<unsigned long long>(site.bytes));
    for (int f = 0; f < site.frames; ++f) {
      if (f) o.Printf(",");
      WriteFrame(site.pcs[f]);
    }
    o.Printf("]}");
  }
  o.Printf("],\"sites_overflow\":%llu}",
           static_cast<unsigned long long>(e ? e->sites_overflow[cls] : 0));
}

const Listed* FindListed(const Listed* list, int n, pid_t tid) {
  for (int i = 0; i < n; ++i) {
    if (list[i].tid == tid) return &list[i];
  }
  return nullptr;
}

void WriteThread(bool* first, pid_t tid, const char* name, const ThreadEntry* e) {
  Out& o = g_out;
  o.Printf("%s\n  {\"tid\":%d,\"name\":", *first ? "" : ",", static_cast<int>(tid));
  *first = false;
  o.String(name);
  o.Printf(",\"main\":%s,\"alive_at_arm\":%s,\"alive_at_freeze\":%s,",
           tid == getpid() ? "true" : "false",
           FindListed(g_at_arm, g_at_arm_count, tid) ? "true" : "false",
           FindListed(g_at_freeze, g_at_freeze_count, tid) ? "true" : "false");
  WriteCounts(e, kVoxtrav);
  o.Printf(",");
  WriteCounts(e, kFastdds);
  o.Printf("}");
}

void WriteReport() {
  const char* env = std::getenv("VOXTRAV_ALLOC_REPORT");
  if (env == nullptr || *env == '\0') return;
  // "%p" in the path stands for the process id (a preloaded child process writes its own).
  char path[4096];
  std::size_t len = 0;
  for (const char* c = env; *c != '\0' && len + 16 < sizeof(path); ++c) {
    if (c[0] == '%' && c[1] == 'p') {
      len += static_cast<std::size_t>(std::snprintf(path + len, 16, "%d", static_cast<int>(getpid())));
      ++c;
    } else {
      path[len++] = *c;
    }
  }
  path[len] = '\0';
  Out& o = g_out;
  o.fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (o.fd < 0) return;
  const int state = g_state.load();
  const std::int64_t end = state == 2 ? g_freeze_ns : MonoNs();
  o.Printf("{\"pid\":%d,\"armed\":%s,\"frozen\":%s,\"armed_s\":%.3f,\"threads_overflow\":%llu,"
           "\"threads\":[",
           static_cast<int>(getpid()), state >= 1 ? "true" : "false", state == 2 ? "true" : "false",
           state >= 1 ? static_cast<double>(end - g_arm_ns) * 1e-9 : 0.0,
           static_cast<unsigned long long>(g_threads_overflow.load()));
  bool first = true;
  const int n = std::min(g_thread_count.load(), kMaxThreads);
  for (int i = 0; i < n; ++i) {
    const ThreadEntry& e = g_threads[i];
    if (e.used.load(std::memory_order_acquire) == 0) continue;
    WriteThread(&first, e.tid, e.name, &e);
  }
  // Threads that never allocated while armed.
  for (const auto& [list, count] : {std::pair<const Listed*, int>{g_at_arm, g_at_arm_count},
                                    std::pair<const Listed*, int>{g_at_freeze, g_at_freeze_count}}) {
    for (int i = 0; i < count; ++i) {
      bool seen = false;
      for (int j = 0; j < n && !seen; ++j) seen = g_threads[j].tid == list[i].tid;
      if (list == g_at_freeze && FindListed(g_at_arm, g_at_arm_count, list[i].tid)) seen = true;
      if (!seen) WriteThread(&first, list[i].tid, list[i].name, nullptr);
    }
  }
  o.Printf("\n]}\n");
  o.Flush();
  close(o.fd);
}

__attribute__((constructor)) void Init() {
  ++t_depth;
  int index = 0;
  dl_iterate_phdr(&OnModule, &index);
  // Warm the unwinder up (it may initialise state on first use).
  Walk w;
  w.n = 0;
  _Unwind_Backtrace(&OnFrame, &w);
  struct sigaction sa {};
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  sa.sa_handler = &OnArm;
  sigaction(SIGUSR1, &sa, nullptr);
  sa.sa_handler = &OnFreeze;
  sigaction(SIGUSR2, &sa, nullptr);
  --t_depth;
}

__attribute__((destructor)) void Fini() {
  ++t_depth;
  int expected = 1;
  if (g_state.compare_exchange_strong(expected, 2)) {
    g_freeze_ns = MonoNs();
  }
  WriteReport();
  --t_depth;
}

}  // namespace

// ---- the C allocator ----------------------------------------------------------------------------
extern "C" {

__attribute__((visibility("default"))) void* malloc(std::size_t size) {
  Note(kMalloc, size);
  return __libc_malloc(size);
}

__attribute__((visibility("default"))) void free(void* p) { __libc_free(p); }

__attribute__((visibility("default"))) void* calloc(std::size_t n, std::size_t size) {
  Note(kCalloc, n * size);
  return __libc_calloc(n, size);
}

__attribute__((visibility("default"))) void* realloc(void* p, std::size_t size) {
  if (size != 0 || p == nullptr) Note(kRealloc, size);
  return __libc_realloc(p, size);
}

__attribute__((visibility("default"))) void* reallocarray(void* p, std::size_t n, std::size_t size) {
  std::size_t bytes = 0;
  if (__builtin_mul_overflow(n, size, &bytes)) {
    errno = ENOMEM;
    return nullptr;
  }
  if (bytes != 0 || p == nullptr) Note(kRealloc, bytes);
  return __libc_realloc(p, bytes);
}

__attribute__((visibility("default"))) int posix_memalign(void** out, std::size_t align,
                                                          std::size_t size) {
  if (align < sizeof(void*) || (align & (align - 1)) != 0) return EINVAL;
  Note(kMemalign, size);
  void* p = Aligned(align, size);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}

__attribute__((visibility("default"))) void* aligned_alloc(std::size_t align, std::size_t size) {
  Note(kMemalign, size);
  return Aligned(align, size);
}

__attribute__((visibility("default"))) void* memalign(std::size_t align, std::size_t size) {
  Note(kMemalign, size);
  return Aligned(align, size);
}

__attribute__((visibility("default"))) void* valloc(std::size_t size) {
  Note(kMemalign, size);
  return __libc_valloc(size);
}

__attribute__((visibility("default"))) void* pvalloc(std::size_t size) {
  Note(kMemalign, size);
  return __libc_pvalloc(size);
}

}  // extern "C"

// ---- operator new / delete ----------------------------------------------------------------------
namespace {
void* NewOrNull(std::size_t size, std::size_t align) {
  Note(kNew, size);
  if (size == 0) size = 1;
  return align <= alignof(std::max_align_t) ? __libc_malloc(size) : Aligned(align, size);
}

void* NewOrThrow(std::size_t size, std::size_t align) {
  for (;;) {
    void* p = NewOrNull(size, align);
    if (p != nullptr) return p;
    std::new_handler handler = std::get_new_handler();
    if (handler == nullptr) throw std::bad_alloc();
    handler();
  }
}
constexpr std::size_t kDefault = alignof(std::max_align_t);
}  // namespace

#define VOXTRAV_EXPORT __attribute__((visibility("default")))
VOXTRAV_EXPORT void* operator new(std::size_t n) { return NewOrThrow(n, kDefault); }
VOXTRAV_EXPORT void* operator new[](std::size_t n) { return NewOrThrow(n, kDefault); }
VOXTRAV_EXPORT void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  return NewOrNull(n, kDefault);
}
VOXTRAV_EXPORT void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  return NewOrNull(n, kDefault);
}
VOXTRAV_EXPORT void* operator new(std::size_t n, std::align_val_t a) {
  return NewOrThrow(n, static_cast<std::size_t>(a));
}
VOXTRAV_EXPORT void* operator new[](std::size_t n, std::align_val_t a) {
  return NewOrThrow(n, static_cast<std::size_t>(a));
}
VOXTRAV_EXPORT void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return NewOrNull(n, static_cast<std::size_t>(a));
}
VOXTRAV_EXPORT void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return NewOrNull(n, static_cast<std::size_t>(a));
}
VOXTRAV_EXPORT void operator delete(void* p) noexcept { __libc_free(p); }
VOXTRAV_EXPORT void operator delete[](void* p) noexcept { __libc_free(p); }
VOXTRAV_EXPORT void operator delete(void* p, std::size_t) noexcept { __libc_free(p); }
VOXTRAV_EXPORT void operator delete[](void* p, std::size_t) noexcept { __libc_free(p); }
VOXTRAV_EXPORT void operator delete(void* p, const std::nothrow_t&) noexcept { __libc_free(p); }
VOXTRAV_EXPORT void operator delete[](void* p, const std::nothrow_t&) noexcept { __libc_free(p); }
VOXTRAV_EXPORT void operator delete(void* p, std::align_val_t) noexcept { __libc_free(p); }
VOXTRAV_EXPORT void operator delete[](void* p, std::align_val_t) noexcept { __libc_free(p); }
VOXTRAV_EXPORT void operator delete(void* p, std::size_t, std::align_val_t) noexcept { __libc_free(p); }
VOXTRAV_EXPORT void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { __libc_free(p); }
VOXTRAV_EXPORT void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept {
  __libc_free(p);
}
VOXTRAV_EXPORT void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept {
  __libc_free(p);
}
