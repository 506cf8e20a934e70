// ---- brainprog/ads/skeleton.py's member_map and combine_saliency in C++: the committee's combination ----

/** One member's share of the combined map, at `size`, float32 in [0, 1]: |SM| (clipped to BOUND) over its
 * maximum, or with `rank` each pixel's dense rank among the map's values over the number of distinct values
 * less one. A degenerate map abstains (all zeros). */
cv::Mat member_map(const cv::Mat& saliency, cv::Size size, bool rank) {
    if (is_degenerate(saliency)) return cv::Mat::zeros(size, CV_32F);
    const cv::Mat magnitude =
        resize_to(map1(saliency, [](float v) { return std::fabs(std::min(std::max(v, -BOUND32), BOUND32)); }), size);
    const float* m = magnitude.ptr<float>();
    const size_t n = magnitude.total();
    cv::Mat out(size, CV_32F);
    float* y = out.ptr<float>();
    if (rank) {
        std::vector<float> values(m, m + n);
        std::sort(values.begin(), values.end());
        values.erase(std::unique(values.begin(), values.end()), values.end());
        const double top = static_cast<float>(std::max<size_t>(values.size() - 1, 1));
        for (size_t i = 0; i < n; ++i) {
            const size_t r = std::lower_bound(values.begin(), values.end(), m[i]) - values.begin();
            y[i] = static_cast<float>(static_cast<double>(r) / top);  // int64 / float32 in NumPy: a double
        }
        return out;
    }
    float peak = m[0];
    for (size_t i = 1; i < n; ++i) peak = std::max(peak, m[i]);
    if (!(peak > 0.0f)) return cv::Mat::zeros(size, CV_32F);
    for (size_t i = 0; i < n; ++i) y[i] = m[i] / peak;
    return out;
}

/** The committee's saliency map: the weighted mean of the members' member_map at the size of the largest of
 * their maps (the first of equals), summed in member order in float32. */
cv::Mat combine_saliency(const std::vector<cv::Mat>& maps, const std::vector<double>& weights, bool rank) {
    cv::Size size = maps[0].size();
    for (const cv::Mat& map : maps)
        if (map.size().area() > size.area()) size = map.size();
    cv::Mat total = cv::Mat::zeros(size, CV_32F);
    double sum = 0.0;
    for (size_t i = 0; i < maps.size(); ++i) {
        sum += weights[i];
        if (weights[i] == 0.0) continue;
        const float weight = static_cast<float>(weights[i]);
        total = map2(total, member_map(maps[i], size, rank), [=](float x, float y) { return x + weight * y; });
    }
    const float divisor = static_cast<float>(sum);
    return map1(total, [=](float x) { return x / divisor; });
}
