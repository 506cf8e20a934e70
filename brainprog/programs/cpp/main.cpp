// ---- detection and the command line ----

/** What the stream makes of one image: SM (pyramid level CM_LEVEL), the proto-object (0/1 at the image's size),
 * the peak of |SM| (x, y) in the image, max |SM| (0 for a degenerate map), the proto-object's pixel count. */
struct Detection {
    cv::Mat saliency;
    cv::Mat proto_object;
    cv::Point peak;
    double peak_value;
    int pixels;
};

/** The program on an HxWx3 uint8 RGB image, at the image's own size. */
Detection detect(const cv::Mat& rgb) {
    Detection found;
    found.saliency = saliency_map(rgb);
    const bool degenerate = is_degenerate(found.saliency);
    found.proto_object =
        proto_region(found.saliency, rgb.size(), PROTO_THRESHOLD, degenerate, found.peak, found.pixels);
    double low, high;
    cv::minMaxLoc(cv::Mat(cv::abs(found.saliency)), &low, &high);
    found.peak_value = degenerate ? 0.0 : high;
    return found;
}

/** detect() at EVALUATION_RESOLUTION (the size the program was evolved at), mapped back to the image's size. */
Detection detect_as_evolved(const cv::Mat& rgb) {
    if (EVALUATION_RESOLUTION.empty() || rgb.size() == EVALUATION_RESOLUTION) return detect(rgb);
    const cv::Mat small = shrink_area(rgb, EVALUATION_RESOLUTION);
    Detection found = detect(small);
    cv::Mat mask;
    cv::resize(found.proto_object, mask, rgb.size(), 0, 0, cv::INTER_NEAREST);
    const double sx = static_cast<double>(rgb.cols) / small.cols, sy = static_cast<double>(rgb.rows) / small.rows;
    found.peak = cv::Point(std::min(static_cast<int>(found.peak.x * sx), rgb.cols - 1),
                           std::min(static_cast<int>(found.peak.y * sy), rgb.rows - 1));
    found.proto_object = mask;
    found.pixels = cv::countNonZero(mask);
    return found;
}

/** An image file as HxWx3 uint8 RGB (EXIF orientation ignored, as brainprog reads images); empty if unreadable. */
cv::Mat read_rgb(const std::string& path) {
    const cv::Mat bgr = cv::imread(path, cv::IMREAD_COLOR | cv::IMREAD_IGNORE_ORIENTATION);
    cv::Mat rgb;
    if (!bgr.empty()) cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    return rgb;
}

bool write_image(const std::string& path, const cv::Mat& image) {
    try {
        return cv::imwrite(path, image);
    } catch (const cv::Exception&) {
        return false;
    }
}

int usage(const char* self) {
    std::fprintf(stderr, "usage: %s IMAGE OUT.png [SALIENCY.tiff]  |  %s --frames DIR [OUT_DIR]\n", self, self);
    return 2;
}

/** The line printed for one image: the peak of |SM| (x y in the image), max |SM|, the proto-object's size. */
std::string peak_line(const Detection& found) {
    char line[160];
    std::snprintf(line, sizeof line, "peak %d %d |SM| %.9g pixels %d\n", found.peak.x, found.peak.y,
                  found.peak_value, found.pixels);
    return line;
}

/** Write the proto-object (0/255 PNG) and, unless `saliency` is empty, SM (float32 TIFF); false on failure. */
bool write_detection(const char* self, const Detection& found, const std::string& mask, const std::string& saliency) {
    const bool written = write_image(mask, found.proto_object * 255);
    if (!written || (!saliency.empty() && !write_image(saliency, found.saliency))) {
        std::fprintf(stderr, "%s: cannot write %s\n", self, (written ? saliency : mask).c_str());
        return false;
    }
    return true;
}

/** IMAGE OUT.png [SALIENCY.tiff]: write the proto-object (0/255), optionally SM (float32), print the peak line. */
int one_image(const char* self, const std::string& image, const std::string& out, const std::string& saliency) {
    const cv::Mat rgb = read_rgb(image);
    if (rgb.empty()) {
        std::fprintf(stderr, "%s: cannot read image %s\n", self, image.c_str());
        return 2;
    }
    const Detection found = detect_as_evolved(rgb);
    if (!write_detection(self, found, out, saliency)) return 2;
    std::fputs(peak_line(found).c_str(), stdout);
    return 0;
}

/** --frames DIR [OUT_DIR]: the proto-object's centroid of each image of DIR (by name), one "NAME X Y" line per
 * frame; the detection time per frame (reading the files excluded), wall and CPU, goes to stderr. With OUT_DIR,
 * each frame's proto-object, SM and peak line also go to OUT_DIR/NAME.png, NAME.tiff and NAME.txt. */
int frames(const char* self, const std::string& folder, const std::string& out) {
    std::vector<std::filesystem::path> paths;
    std::error_code error;
    for (const auto& entry : std::filesystem::directory_iterator(folder, error)) {
        std::string suffix = entry.path().extension().string();
        std::transform(suffix.begin(), suffix.end(), suffix.begin(), [](unsigned char c) { return std::tolower(c); });
        if (entry.is_regular_file() && (suffix == ".jpg" || suffix == ".jpeg" || suffix == ".png" ||
                                        suffix == ".bmp" || suffix == ".tif" || suffix == ".tiff"))
            paths.push_back(entry.path());
    }
    if (error || paths.empty()) {
        std::fprintf(stderr, "%s: no image files in %s\n", self, folder.c_str());
        return 2;
    }
    std::sort(paths.begin(), paths.end());
    double seconds = 0.0, cpu_seconds = 0.0;
    for (const auto& path : paths) {
        const cv::Mat rgb = read_rgb(path.string());
        if (rgb.empty()) {
            std::fprintf(stderr, "%s: cannot read image %s\n", self, path.c_str());
            return 2;
        }
        const auto start = std::chrono::steady_clock::now();
        const std::clock_t cpu_start = std::clock();
        const Detection found = detect_as_evolved(rgb);
        seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        cpu_seconds += static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC;
        const std::string name = path.filename().string();
        if (!out.empty()) {
            const std::filesystem::path stem = std::filesystem::path(out) / path.stem();
            std::FILE* text = std::fopen((stem.string() + ".txt").c_str(), "w");
            const bool written = text != nullptr && std::fputs(peak_line(found).c_str(), text) >= 0;
            if (text != nullptr) std::fclose(text);
            if (!written) {
                std::fprintf(stderr, "%s: cannot write %s.txt\n", self, stem.c_str());
                return 2;
            }
            if (!write_detection(self, found, stem.string() + ".png", stem.string() + ".tiff")) return 2;
        }
        const cv::Moments moments = cv::moments(found.proto_object, true);
        std::printf("%s %.3f %.3f\n", name.c_str(), moments.m10 / moments.m00, moments.m01 / moments.m00);
    }
    std::fprintf(stderr, "%zu frames, %.3f ms per frame (detection), %.3f ms of CPU\n", paths.size(),
                 1e3 * seconds / paths.size(), 1e3 * cpu_seconds / paths.size());
    return 0;
}

int main(int argc, char** argv) {
#ifdef __GLIBC__
    // keep freed blocks (the stream makes and drops many 0.1-2 MB maps), as brainprog's allocator.py does
    mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES);
    mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES);
#endif
    if ((argc == 3 || argc == 4) && std::string(argv[1]) == "--frames")
        return frames(argv[0], argv[2], argc == 4 ? argv[3] : "");
    if (argc == 3 || argc == 4) return one_image(argv[0], argv[1], argv[2], argc == 4 ? argv[3] : "");
    return usage(argv[0]);
}
