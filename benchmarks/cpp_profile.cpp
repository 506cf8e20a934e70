// Where an exported C++ program spends a frame: detect_as_evolved() on one image, N times, for `perf record`.
//
//   brainprog export table7 --out /tmp/t7/best.cpp
//   g++ -std=c++17 -O3 -march=native -ffp-contract=off -fno-math-errno -fno-trapping-math -g \
//       -DBEST='"/tmp/t7/best.cpp"' benchmarks/cpp_profile.cpp -o /tmp/t7/profile $(pkg-config --cflags --libs opencv4)
//   perf record -o /tmp/t7/perf.data /tmp/t7/profile FRAME.jpg 400 && perf report -i /tmp/t7/perf.data --no-children
//
// Prints the best and mean CPU ms per detection (one OpenCV thread), the exported program's own settings.
#define main exported_main
#include BEST
#undef main

#include <ctime>

static double cpu_seconds() {
    timespec now;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &now);
    return now.tv_sec + 1e-9 * now.tv_nsec;
}

int main(int argc, char** argv) {
    if (argc != 3) {
        std::fprintf(stderr, "usage: %s IMAGE REPEATS\n", argv[0]);
        return 2;
    }
#ifdef __GLIBC__
    mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES);
    mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES);
#endif
    cv::setNumThreads(1);
    const cv::Mat rgb = read_rgb(argv[1]);
    const int repeats = std::atoi(argv[2]);
    if (rgb.empty() || repeats < 1) return usage(argv[0]);
    double best = 1e9, total = 0.0;
    for (int i = 0; i < repeats; ++i) {
        const double start = cpu_seconds();
        detect_as_evolved(rgb);
        const double spent = cpu_seconds() - start;
        best = std::min(best, spent);
        total += spent;
    }
    std::printf("CPU ms per detection: best %.3f, mean %.3f (%d runs)\n", 1e3 * best, 1e3 * total / repeats, repeats);
    return 0;
}
