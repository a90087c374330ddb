# Timing of one processing stage over the recent processed scans (see GetStatus).

# Stage name: "conversion" (PointCloud2 decode), "projection", "extraction", "query",
# "verification", "insertion" (database commit and index update), "total" (the detector's whole
# process() call), "latency" (PointCloud2 arrival at the nodelet to publication of the result,
# queueing and tf lookup included).
string stage
# Median, 95th percentile and maximum over the window, milliseconds.
float64 median_ms
float64 p95_ms
float64 max_ms
