-- ScanCloud store, version 4: running totals per survey, so that a survey's statistics are one
-- row to read instead of a scan of every point and A-scan (at 10^8 points the scan took most
-- of a core under the soak's query mix). The ingest updates a survey's row in the transaction
-- that inserts its points and A-scans (service/store/writer.py), so the totals always equal
-- the aggregates of the committed rows; rows are never updated or deleted, so sums, counts,
-- minima and maxima only accumulate. Stores made before this version are backfilled here.

CREATE TABLE survey_totals (
    survey_id      VARCHAR PRIMARY KEY,
    points         BIGINT NOT NULL DEFAULT 0,
    x_min_m        DOUBLE,
    x_max_m        DOUBLE,
    y_min_m        DOUBLE,
    y_max_m        DOUBLE,
    depth_min_m    DOUBLE,
    depth_max_m    DOUBLE,
    amplitude_max  DOUBLE,
    amplitude_sum  DOUBLE NOT NULL DEFAULT 0,
    last_point_id  BIGINT,
    traces         BIGINT NOT NULL DEFAULT 0,
    first_t_s      DOUBLE,
    last_t_s       DOUBLE,
    segments       BIGINT NOT NULL DEFAULT 0
);

INSERT INTO survey_totals
SELECT s.id,
       coalesce(p.n, 0), p.x_min, p.x_max, p.y_min, p.y_max, p.d_min, p.d_max, p.a_max,
       coalesce(p.a_sum, 0), p.last_id,
       coalesce(a.n, 0), a.t_min, a.t_max,
       coalesce(g.n, 0)
FROM surveys s
LEFT JOIN (
    SELECT survey_id, count(*) AS n, min(x_m) AS x_min, max(x_m) AS x_max, min(y_m) AS y_min,
           max(y_m) AS y_max, min(depth_m) AS d_min, max(depth_m) AS d_max,
           max(amplitude) AS a_max, sum(amplitude) AS a_sum, max(id) AS last_id
    FROM points GROUP BY survey_id
) p ON p.survey_id = s.id
LEFT JOIN (
    SELECT survey_id, count(*) AS n, min(t_s) AS t_min, max(t_s) AS t_max
    FROM ascans GROUP BY survey_id
) a ON a.survey_id = s.id
LEFT JOIN (SELECT survey_id, count(*) AS n FROM segments GROUP BY survey_id) g
    ON g.survey_id = s.id;
