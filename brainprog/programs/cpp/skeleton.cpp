// ---- helpers: brainprog's primitives/kernels.py (finite, the mean) in C++ ----

/** Clip into [-BOUND, BOUND] and replace NaN by 0, in place (m is a fresh float32 map); returns m. */
cv::Mat finite(cv::Mat m) {
    float* p = m.ptr<float>();
    for (size_t i = 0, n = m.total(); i < n; ++i) {
        const float v = p[i];
        p[i] = std::isnan(v) ? 0.0f : std::min(std::max(v, -BOUND32), BOUND32);
    }
    return m;
}

/** e^x of a float: 2^k 2^f with k = round(x log2 e), evaluated in double (e^(f ln 2) by its Taylor series to
 * degree 9, |f| <= 1/2: within 1e-11 relative) and rounded to float once. Correctly rounded but in near-ties (it
 * differs from glibc's expf by 1 ulp on 0.007 % of the floats in [-20, 20], never more); for |x| <= 700. Unlike
 * expf it has no table and no branch, so loops of it vectorise (with AVX2: -march=native). NaN stays NaN. */
inline float exp32(float x) {
    constexpr double SHIFT = 6755399441055744.0;  // 1.5 * 2^52: t + SHIFT holds round(t) in its low bits
    const double t = static_cast<double>(x) * 1.4426950408889634;
    const double shifted = t + SHIFT;
    const double u = static_cast<double>(x) - (shifted - SHIFT) * 0.6931471805599453;
    double p = 1.0 / 362880.0;
    for (const double c : {1.0 / 40320.0, 1.0 / 5040.0, 1.0 / 720.0, 1.0 / 120.0, 1.0 / 24.0, 1.0 / 6.0, 0.5, 1.0, 1.0})
        p = p * u + c;
    std::uint64_t bits;
    std::memcpy(&bits, &shifted, sizeof bits);
    bits = (bits + 1023) << 52;  // 2^round(t) as a double's bits
    double scale;
    std::memcpy(&scale, &bits, sizeof scale);
    return x == x ? static_cast<float>(p * scale) : x;
}

/** f of each pixel of a (continuous float32) map, as a new map. */
template <class F>
cv::Mat map1(const cv::Mat& a, F f) {
    CV_Assert(a.type() == CV_32F && a.isContinuous());
    cv::Mat out(a.size(), CV_32F);
    const float* x = a.ptr<float>();
    float* y = out.ptr<float>();
    for (size_t i = 0, n = a.total(); i < n; ++i) y[i] = f(x[i]);
    return out;
}

/** f of each pair of pixels of two maps of one size, as a new map. */
template <class F>
cv::Mat map2(const cv::Mat& a, const cv::Mat& b, F f) {
    CV_Assert(a.type() == CV_32F && b.type() == CV_32F && a.size() == b.size());
    CV_Assert(a.isContinuous() && b.isContinuous());
    cv::Mat out(a.size(), CV_32F);
    const float* x = a.ptr<float>();
    const float* z = b.ptr<float>();
    float* y = out.ptr<float>();
    for (size_t i = 0, n = a.total(); i < n; ++i) y[i] = f(x[i], z[i]);
    return out;
}

/** NumPy's float32 sum: pairwise, eight accumulators per block of at most 128 values. */
float pairwise_sum(const float* a, size_t n) {
    if (n < 8) {
        float sum = 0.0f;
        for (size_t i = 0; i < n; ++i) sum += a[i];
        return sum;
    }
    if (n <= 128) {
        float r[8];
        for (int j = 0; j < 8; ++j) r[j] = a[j];
        const size_t blocks = n - n % 8;
        for (size_t i = 8; i < blocks; i += 8)
            for (int j = 0; j < 8; ++j) r[j] += a[i + j];
        float sum = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for (size_t i = blocks; i < n; ++i) sum += a[i];
        return sum;
    }
    size_t half = n / 2;
    half -= half % 8;
    return pairwise_sum(a, half) + pairwise_sum(a + half, n - half);
}

/** The mean of a map as NumPy's a.mean(dtype=np.float64) gives it (to an ulp of a double): a double sum over the
    count, not rounded to float32, so no pixel of a constant map lies above its mean. */
double mean_of(const cv::Mat& a) {
    CV_Assert(a.type() == CV_32F && a.isContinuous());
    const float* p = a.ptr<float>();
    double sum = 0.0;
    for (size_t i = 0, n = a.total(); i < n; ++i) sum += p[i];
    return sum / static_cast<double>(a.total());
}

/** A side x side uint8 structuring element. */
cv::Mat element(int side, std::initializer_list<unsigned char> values) {
    cv::Mat m(side, side, CV_8U);
    std::copy(values.begin(), values.end(), m.ptr<unsigned char>());
    return m;
}

// ---- brainprog/ads/skeleton.py in C++: the fixed artificial dorsal stream ----

/** uint8 values times 1/255 in float32 (NumPy's uint8 array * np.float32(1 / 255)), of any channel count. */
cv::Mat scaled_bytes(const cv::Mat& bytes) {
    CV_Assert(bytes.depth() == CV_8U && bytes.isContinuous());
    cv::Mat out(bytes.size(), CV_MAKETYPE(CV_32F, bytes.channels()));
    const unsigned char* p = bytes.ptr<unsigned char>();
    float* q = out.ptr<float>();
    for (size_t i = 0, n = bytes.total() * bytes.channels(); i < n; ++i) q[i] = static_cast<float>(p[i]) * INV255;
    return out;
}

/** The colour terminals of an HxWx3 uint8 RGB image (float32 in [0, 1]) and the opponencies, each computed
 * on first use and kept: Ir Ig Ib (RGB), Ic Im Iy Ik (CMYK), Ih Is Iv (HSV), rgopon byopon (Itti-Koch). */
class Channels {
public:
    explicit Channels(const cv::Mat& rgb) : rgb_(rgb) { CV_Assert(rgb.type() == CV_8UC3 && rgb.isContinuous()); }
    const cv::Mat& operator[](const std::string& name);
    cv::Size size() const { return rgb_.size(); }

private:
    cv::Mat rgb_;
    std::map<std::string, cv::Mat> known_;
    void opponents();
};

const cv::Mat& Channels::operator[](const std::string& name) {
    const auto found = known_.find(name);
    if (found != known_.end()) return found->second;
    cv::Mat value;
    if (name == "Ir" || name == "Ig" || name == "Ib") {
        cv::Mat planes[3];
        cv::split(rgb_, planes);
        const char* names[3] = {"Ir", "Ig", "Ib"};
        for (int c = 0; c < 3; ++c) known_[names[c]] = scaled_bytes(planes[c]);
        return known_[name];
    } else if (name == "Iv") {
        const cv::Mat r = (*this)["Ir"], g = (*this)["Ig"], b = (*this)["Ib"];
        value = map2(map2(r, g, [](float x, float y) { return std::max(x, y); }), b,
                     [](float x, float y) { return std::max(x, y); });
    } else if (name == "Ik") {
        value = map1((*this)["Iv"], [](float v) { return 1.0f - v; });
    } else if (name == "Ic" || name == "Im" || name == "Iy") {
        const cv::Mat base = (*this)[name == "Ic" ? "Ir" : name == "Im" ? "Ig" : "Ib"];
        value = map2((*this)["Iv"], base, [](float v, float x) { return v > EPS32 ? (v - x) / v : 0.0f; });
    } else if (name == "Ih" || name == "Is") {
        cv::Mat hsv;
        cv::cvtColor(scaled_bytes(rgb_), hsv, cv::COLOR_RGB2HSV);
        cv::Mat planes[3];
        cv::split(hsv, planes);
        known_["Ih"] = map1(planes[0], [](float h) { return h * INV360; });
        known_["Is"] = planes[1];
        return known_[name];
    } else if (name == "rgopon" || name == "byopon") {
        opponents();
        return known_[name];
    } else {
        throw std::invalid_argument(name + " is not a colour terminal");
    }
    return known_[name] = value;
}

/** VM_I = (Ir + Ig + Ib) / 3, the fixed intensity visual map. */
cv::Mat intensity(Channels& channels) {
    const cv::Mat r = channels["Ir"], g = channels["Ig"], b = channels["Ib"];
    return map2(map2(r, g, [](float x, float y) { return x + y; }), b, [](float x, float y) { return (x + y) * INV3; });
}

/** Itti-Koch red-green and blue-yellow opponencies of the broadly tuned colour channels R, G, B, Y; hue is
 * decoupled from intensity by dividing by it where it exceeds a tenth of its maximum. */
void Channels::opponents() {
    const cv::Mat lum = intensity(*this);
    const cv::Mat r = (*this)["Ir"], g = (*this)["Ig"], b = (*this)["Ib"];
    double low, high;
    cv::minMaxLoc(lum, &low, &high);
    const float bright = static_cast<float>(std::max(high * 0.1, EPS));
    cv::Mat rg(lum.size(), CV_32F), by(lum.size(), CV_32F);
    const float *pl = lum.ptr<float>(), *pr = r.ptr<float>(), *pg = g.ptr<float>(), *pb = b.ptr<float>();
    float *qrg = rg.ptr<float>(), *qby = by.ptr<float>();
    for (size_t i = 0, n = lum.total(); i < n; ++i) {
        const float scale = pl[i] > bright ? 1.0f / pl[i] : 0.0f;
        const float rn = pr[i] * scale, gn = pg[i] * scale, bn = pb[i] * scale;
        const float red = std::max(rn - (gn + bn) * 0.5f, 0.0f);
        const float green = std::max(gn - (rn + bn) * 0.5f, 0.0f);
        const float blue = std::max(bn - (rn + gn) * 0.5f, 0.0f);
        const float yellow = std::max((rn + gn) * 0.5f - std::fabs(rn - gn) * 0.5f - bn, 0.0f);
        qrg[i] = red - green;
        qby[i] = blue - yellow;
    }
    known_["rgopon"] = finite(rg);
    known_["byopon"] = finite(by);
}

/** Dyadic Gaussian pyramid; a level never shrinks below 1x1 (it repeats the previous one). */
std::vector<cv::Mat> gaussian_pyramid(const cv::Mat& image, int levels) {
    std::vector<cv::Mat> pyramid{image};
    for (int level = 1; level < levels; ++level) {
        const cv::Mat prev = pyramid.back();
        if (prev.rows < 2 || prev.cols < 2) {
            pyramid.push_back(prev);
            continue;
        }
        cv::Mat down;
        cv::pyrDown(prev, down, cv::Size((prev.cols + 1) / 2, (prev.rows + 1) / 2));
        pyramid.push_back(down);
    }
    return pyramid;
}

/** Size of pyramid level `level` of an image of `size`, as gaussian_pyramid makes it. */
cv::Size level_shape(cv::Size size, int level, int levels) {
    int h = size.height, w = size.width;
    for (int i = 0; i < std::min(level, levels - 1); ++i) {
        if (h < 2 || w < 2) break;
        h = (h + 1) / 2;
        w = (w + 1) / 2;
    }
    return cv::Size(w, h);
}

/** The centre prior CP: a Gaussian at the centre of a map of `size`, sigma a sixth of each side. */
cv::Mat centre_prior(cv::Size size) {
    const int h = size.height, w = size.width;
    cv::Mat prior(size, CV_32F);
    for (int i = 0; i < h; ++i) {
        const double y = (i - (h - 1) / 2.0) / (h / 6.0);
        float* row = prior.ptr<float>(i);
        for (int j = 0; j < w; ++j) {
            const double x = (j - (w - 1) / 2.0) / (w / 6.0);
            row[j] = static_cast<float>(std::exp(-0.5 * (y * y + x * x)));
        }
    }
    return prior;
}

/** Bilinear resize to `size` (the map itself when already that size). */
cv::Mat resize_to(const cv::Mat& image, cv::Size size) {
    if (image.size() == size) return image;
    cv::Mat out;
    cv::resize(image, out, size, 0, 0, cv::INTER_LINEAR);
    return out;
}

/** One axis of OpenCV's INTER_AREA shrink by a non-integer factor (its computeResizeAreaTab): for each output
 * index, the source indices it covers and their weights, padded with zero weights to `taps` per output. */
struct AreaAxis {
    int taps = 0;                    // the most taps of an output index
    std::vector<int> first{0};       // output index d reads taps first[d] to first[d + 1] - 1
    std::vector<int> source;
    std::vector<float> weight;
};

AreaAxis area_axis(int source_size, int size, double scale, bool pad) {
    std::vector<std::vector<std::pair<int, float>>> cells(size);
    for (int d = 0; d < size; ++d) {
        const double f1 = d * scale, f2 = f1 + scale, cell = std::min(scale, source_size - f1);
        int s2 = std::min(static_cast<int>(std::floor(f2)), source_size - 1);
        const int s1 = std::min(static_cast<int>(std::ceil(f1)), s2);
        if (s1 - f1 > 1e-3) cells[d].emplace_back(s1 - 1, static_cast<float>((s1 - f1) / cell));
        for (int s = s1; s < s2; ++s) cells[d].emplace_back(s, static_cast<float>(1.0 / cell));
        if (f2 - s2 > 1e-3) cells[d].emplace_back(s2, static_cast<float>(std::min(std::min(f2 - s2, 1.0), cell) / cell));
    }
    AreaAxis axis;
    for (const auto& taps : cells) axis.taps = std::max(axis.taps, static_cast<int>(taps.size()));
    for (const auto& taps : cells) {
        const int count = pad ? axis.taps : static_cast<int>(taps.size());
        for (int k = 0; k < count; ++k) {  // a padded tap adds source * 0 = +0: the sums stay exact
            const bool real = k < static_cast<int>(taps.size());
            axis.source.push_back(taps[real ? k : taps.size() - 1].first);
            axis.weight.push_back(real ? taps[k].second : 0.0f);
        }
        axis.first.push_back(static_cast<int>(axis.source.size()));
    }
    return axis;
}

/** cv::resize(rgb, size, INTER_AREA) of an HxWx3 uint8 image, bit for bit, ~2x faster where OpenCV shrinks by a
 * non-integer factor: the same float products and sums in the same order, but each output pixel's row sum kept in
 * a register (two pixels at a time) instead of OpenCV's read-modify-write of a buffer per tap. */
cv::Mat shrink_area(const cv::Mat& rgb, cv::Size size) {
    const double scale_x = 1.0 / (static_cast<double>(size.width) / rgb.cols);
    const double scale_y = 1.0 / (static_cast<double>(size.height) / rgb.rows);
    const bool integer = std::abs(scale_x - std::round(scale_x)) < DBL_EPSILON &&
                         std::abs(scale_y - std::round(scale_y)) < DBL_EPSILON;
    if (rgb.type() != CV_8UC3 || scale_x < 1 || scale_y < 1 || integer) {  // OpenCV's other paths
        cv::Mat out;
        cv::resize(rgb, out, size, 0, 0, cv::INTER_AREA);
        return out;
    }
    const AreaAxis across = area_axis(rgb.cols, size.width, scale_x, true);
    const AreaAxis down = area_axis(rgb.rows, size.height, scale_y, false);
    const int taps = across.taps, width = 3 * size.width;
    std::vector<float> row(3 * rgb.cols), sums(width), total(width);
    cv::Mat out(size, CV_8UC3);
    for (int dy = 0; dy < size.height; ++dy) {
        for (int j = down.first[dy]; j < down.first[dy + 1]; ++j) {
            const unsigned char* source = rgb.ptr<unsigned char>(down.source[j]);
            for (size_t i = 0; i < row.size(); ++i) row[i] = source[i];
            for (int dx = 0; dx < size.width; dx += 2) {
                const bool pair = dx + 1 < size.width;
                const int* i0 = &across.source[dx * taps];
                const float* w0 = &across.weight[dx * taps];
                const int* i1 = pair ? i0 + taps : i0;
                const float* w1 = pair ? w0 + taps : w0;
                float a0 = 0.0f, b0 = 0.0f, c0 = 0.0f, a1 = 0.0f, b1 = 0.0f, c1 = 0.0f;
                for (int k = 0; k < taps; ++k) {
                    const float *p = &row[3 * i0[k]], *q = &row[3 * i1[k]];
                    a0 = a0 + p[0] * w0[k], b0 = b0 + p[1] * w0[k], c0 = c0 + p[2] * w0[k];
                    a1 = a1 + q[0] * w1[k], b1 = b1 + q[1] * w1[k], c1 = c1 + q[2] * w1[k];
                }
                sums[3 * dx] = a0, sums[3 * dx + 1] = b0, sums[3 * dx + 2] = c0;
                if (pair) sums[3 * dx + 3] = a1, sums[3 * dx + 4] = b1, sums[3 * dx + 5] = c1;
            }
            const float beta = down.weight[j];
            if (j == down.first[dy])
                for (int i = 0; i < width; ++i) total[i] = beta * sums[i];
            else
                for (int i = 0; i < width; ++i) total[i] += beta * sums[i];
        }
        unsigned char* target = out.ptr<unsigned char>(dy);
        for (int i = 0; i < width; ++i) target[i] = cv::saturate_cast<unsigned char>(total[i]);
    }
    return out;
}

/** Itti's N(.): scale to [0, 1], then multiply by (1 - m)^2, m = mean of the other local maxima (those above
 * 0.05, the largest value of their 3x3 neighbourhood). A constant map gives zeros. */
cv::Mat itti_normalize(const cv::Mat& image) {
    double low, high;
    cv::minMaxLoc(image, &low, &high);
    const bool live = high - low > EPS;
    const float low32 = static_cast<float>(low);
    const float scale32 = static_cast<float>(live ? 1.0 / (high - low) : 0.0);
    const cv::Mat scaled = map1(image, [=](float v) { return (v - low32) * scale32; });
    cv::Mat around;
    cv::dilate(scaled, around, cv::Mat::ones(3, 3, CV_8U));
    std::vector<float> peaks;
    const float *s = scaled.ptr<float>(), *d = around.ptr<float>();
    for (size_t i = 0, n = scaled.total(); i < n; ++i)
        if (s[i] == d[i] && s[i] > 0.05f) peaks.push_back(s[i]);
    const size_t found = peaks.size();
    double factor = 0.0;
    if (live) {
        const double others =
            found > 1 ? (static_cast<double>(pairwise_sum(peaks.data(), found)) - 1.0) / (found - 1) : 0.0;
        factor = (1.0 - others) * (1.0 - others);
    }
    const float factor32 = static_cast<float>(factor);
    return map1(scaled, [=](float v) { return v * factor32; });
}

/** Centre-surround of one visual map: the sum over c, s = c + delta of N(|VM(c) - VM(s)|) at cm_level,
 * normalised once more with N(.). */
cv::Mat conspicuity(const cv::Mat& visual_map, const std::vector<int>& centres, const std::vector<int>& deltas,
                    int cm_level, int levels) {
    const std::vector<cv::Mat> pyramid = gaussian_pyramid(finite(visual_map.clone()), levels);
    const cv::Size out_size = pyramid[cm_level].size();
    cv::Mat total = cv::Mat::zeros(out_size, CV_32F);
    for (int c : centres) {
        const cv::Mat& centre = pyramid[c];
        for (int delta : deltas) {
            const cv::Mat surround = resize_to(pyramid[std::min(c + delta, levels - 1)], centre.size());
            const cv::Mat contrast = map2(centre, surround, [](float x, float y) { return std::fabs(x - y); });
            const cv::Mat normalised = resize_to(itti_normalize(contrast), out_size);
            total = map2(total, normalised, [](float x, float y) { return x + y; });
        }
    }
    return itti_normalize(total);
}

/** True when a saliency map cannot define a proto-object (constant, or not finite). */
bool is_degenerate(const cv::Mat& saliency) {
    const float* p = saliency.ptr<float>();
    const size_t n = saliency.total();
    float low32 = p[0], high32 = p[0];
    bool any_nan = false;
    for (size_t i = 0; i < n; ++i) {
        any_nan = any_nan || std::isnan(p[i]);
        low32 = std::min(low32, p[i]);
        high32 = std::max(high32, p[i]);
    }
    const double low = low32, high = high32;
    if (any_nan || !std::isfinite(low) || !std::isfinite(high)) return true;
    double smallest, largest;
    if (low >= 0.0) {
        smallest = low;
        largest = high;
    } else if (high <= 0.0) {
        smallest = -high;
        largest = -low;
    } else {
        float nearest = std::fabs(p[0]);
        for (size_t i = 0; i < n; ++i) nearest = std::min(nearest, std::fabs(p[i]));
        smallest = nearest;
        largest = std::max(-low, high);
    }
    return !(largest - smallest > EPS * std::max(1.0, largest));
}

/** The proto-object as a 0/1 uint8 map of `size`: spread from the peak of |SM| (upsampled to `size`) over the
 * 8-connected region at or above threshold * peak; the peak pixel alone when `single` or the peak is 0. */
cv::Mat proto_region(const cv::Mat& saliency, cv::Size size, double threshold, bool single, cv::Point& peak,
                     int& area) {
    const cv::Mat magnitude =
        resize_to(map1(saliency, [](float v) { return std::fabs(std::min(std::max(v, -BOUND32), BOUND32)); }), size);
    const float* m = magnitude.ptr<float>();
    size_t best = 0;
    for (size_t i = 1, n = magnitude.total(); i < n; ++i)
        if (m[i] > m[best]) best = i;
    peak = cv::Point(static_cast<int>(best % size.width), static_cast<int>(best / size.width));
    const double top = m[best];
    if (single || !(top > 0.0)) {
        cv::Mat region = cv::Mat::zeros(size, CV_8U);
        region.at<unsigned char>(peak) = 1;
        area = 1;
        return region;
    }
    const float cut = static_cast<float>(threshold * top);
    cv::Mat above(size, CV_8U);
    unsigned char* a = above.ptr<unsigned char>();
    for (size_t i = 0, n = magnitude.total(); i < n; ++i) a[i] = m[i] >= cut ? 1 : 0;
    cv::Mat mask = cv::Mat::zeros(size.height + 2, size.width + 2, CV_8U);
    area = cv::floodFill(above, mask, peak, cv::Scalar(1), nullptr, cv::Scalar(0), cv::Scalar(0),
                         8 | cv::FLOODFILL_MASK_ONLY | (1 << 8));
    return mask(cv::Rect(1, 1, size.width, size.height)).clone();
}
