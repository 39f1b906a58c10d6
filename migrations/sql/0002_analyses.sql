-- ScanCloud store, version 2: idempotency keys and read paths of analyses and rewards.
-- The RoI worker may post the same analysis again after a restart or a lost answer: one
-- analysis per (survey, last point id it saw) is stored; rewards are keyed by their primary
-- key (survey_id, cart, step) since version 1.

CREATE UNIQUE INDEX analyses_survey_last_point ON analyses (survey_id, last_point_id);

-- Stable analytics views over the worker's results (documented in docs/store.md).
CREATE VIEW v_analyses AS
SELECT a.survey_id, a.id AS analysis_id, a.created_at, a.last_point_id, a.n_points,
       a.roi_n_points, a.volume_m3, a.label, a.class_entropy, a.r_roi, a.r_sc,
       (SELECT count(*) FROM rewards r
        WHERE r.survey_id = a.survey_id AND r.analysis_id = a.id) AS n_rewards
FROM analyses a;

CREATE VIEW v_rewards AS
SELECT r.survey_id, r.cart, r.step, r.seq, r.r_amp, r.r_roi, r.r_sc, r.reward,
       r.analysis_id, r.created_at, a.t_s, a.x_m, a.y_m
FROM rewards r
LEFT JOIN ascans a ON a.survey_id = r.survey_id AND a.cart = r.cart AND a.seq = r.seq;
