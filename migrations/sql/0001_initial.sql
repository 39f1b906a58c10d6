-- ScanCloud store, version 1. Units are in the column names; times are seconds since the
-- Unix epoch unless typed TIMESTAMPTZ. See docs/store.md for what each table guarantees.

CREATE TABLE surveys (
    id                VARCHAR PRIMARY KEY,
    name              VARCHAR NOT NULL DEFAULT '',
    velocity_m_per_ns DOUBLE NOT NULL,
    x_min_m           DOUBLE NOT NULL,
    x_max_m           DOUBLE NOT NULL,
    y_min_m           DOUBLE NOT NULL,
    y_max_m           DOUBLE NOT NULL,
    max_depth_m       DOUBLE NOT NULL,
    medium            VARCHAR NOT NULL DEFAULT '',
    scene             JSON,
    created_at        TIMESTAMPTZ NOT NULL DEFAULT now()
);

CREATE TABLE carts (
    survey_id           VARCHAR NOT NULL,
    id                  VARCHAR NOT NULL,
    reference_amplitude DOUBLE,
    first_seen          TIMESTAMPTZ NOT NULL DEFAULT now(),
    PRIMARY KEY (survey_id, id)
);

-- One sealed Parquet file of raw traces, written before the transaction that adds this row.
CREATE TABLE segments (
    id               BIGINT PRIMARY KEY,
    survey_id        VARCHAR NOT NULL,
    cart             VARCHAR NOT NULL,
    path             VARCHAR NOT NULL,  -- relative to the store's raw/ folder
    n_traces         INTEGER NOT NULL,
    first_seq        BIGINT NOT NULL,
    last_seq         BIGINT NOT NULL,
    n_samples        INTEGER NOT NULL,
    sample_type      VARCHAR NOT NULL,  -- float32 | int16
    dt_ns            DOUBLE NOT NULL,
    time_zero_sample DOUBLE NOT NULL,
    antenna_freq_hz  DOUBLE NOT NULL,
    antenna_offset_m DOUBLE NOT NULL,
    bytes            BIGINT NOT NULL,
    created_at       TIMESTAMPTZ NOT NULL DEFAULT now()
);

-- One row per stored A-scan: (survey_id, cart, seq) is unique (the ingest enforces it).
CREATE TABLE ascans (
    survey_id   VARCHAR NOT NULL,
    cart        VARCHAR NOT NULL,
    seq         BIGINT NOT NULL,
    t_s         DOUBLE NOT NULL,
    x_m         DOUBLE NOT NULL,
    y_m         DOUBLE NOT NULL,
    heading_rad FLOAT NOT NULL,
    stacks      USMALLINT NOT NULL,
    segment_id  BIGINT NOT NULL,
    segment_row INTEGER NOT NULL,
    n_points    UTINYINT NOT NULL,
    r_amp       FLOAT NOT NULL      -- strongest normalised envelope peak (0 when none)
);

-- The ScanCloud: picked envelope peaks; rows of a batch are stored in Z-order (zkey).
CREATE TABLE points (
    id        BIGINT NOT NULL,      -- monotonic over commits: the cursor of incremental reads
    survey_id VARCHAR NOT NULL,
    cart      VARCHAR NOT NULL,
    seq       BIGINT NOT NULL,
    rank      UTINYINT NOT NULL,
    x_m       DOUBLE NOT NULL,
    y_m       DOUBLE NOT NULL,
    twt_ns    FLOAT NOT NULL,
    depth_m   FLOAT NOT NULL,
    amplitude FLOAT NOT NULL,
    zkey      UBIGINT NOT NULL
);

CREATE TABLE analyses (
    id            BIGINT PRIMARY KEY,
    survey_id     VARCHAR NOT NULL,
    created_at    TIMESTAMPTZ NOT NULL DEFAULT now(),
    last_point_id BIGINT NOT NULL,
    n_points      BIGINT NOT NULL,
    roi_n_points  BIGINT,
    roi_box       JSON,
    thresholds    JSON,
    entropies     JSON,
    volume_m3     DOUBLE,
    class_probs   JSON,
    label         VARCHAR,
    class_entropy DOUBLE,
    r_roi         DOUBLE,
    r_sc          DOUBLE,
    properties    JSON
);

CREATE TABLE rewards (
    survey_id   VARCHAR NOT NULL,
    cart        VARCHAR NOT NULL,
    step        BIGINT NOT NULL,
    seq         BIGINT,
    r_amp       DOUBLE,
    r_roi       DOUBLE,
    r_sc        DOUBLE,
    reward      DOUBLE NOT NULL,
    analysis_id BIGINT,
    created_at  TIMESTAMPTZ NOT NULL DEFAULT now(),
    PRIMARY KEY (survey_id, cart, step)
);

-- Stable analytics views (public surface, documented in docs/store.md).
CREATE VIEW v_points AS
SELECT p.survey_id, p.cart, p.seq, p.id AS point_id, p.rank, p.x_m, p.y_m, p.depth_m,
       p.twt_ns, p.amplitude, a.t_s
FROM points p
JOIN ascans a USING (survey_id, cart, seq);

CREATE VIEW v_ascans AS
SELECT a.survey_id, a.cart, a.seq, a.t_s, a.x_m, a.y_m, a.heading_rad, a.stacks, a.n_points,
       a.r_amp, s.n_samples, s.sample_type, s.dt_ns, s.time_zero_sample, s.antenna_freq_hz,
       s.antenna_offset_m, s.path AS segment_path, a.segment_row
FROM ascans a
JOIN segments s ON s.id = a.segment_id;

CREATE VIEW v_surveys AS
SELECT s.id AS survey_id, s.name, s.medium, s.velocity_m_per_ns, s.created_at,
       (SELECT count(*) FROM carts c WHERE c.survey_id = s.id) AS carts,
       (SELECT count(*) FROM ascans a WHERE a.survey_id = s.id) AS traces,
       (SELECT count(*) FROM points p WHERE p.survey_id = s.id) AS points
FROM surveys s;
