-- ScanCloud store, version 3: the polarity of each ScanCloud point.
-- polarity is the sign (-1, 0 or +1) of the cleaned trace at the picked envelope peak, i.e. the
-- sign of the reflection (scancloud.amplitude.Picks.polarity); the RoI worker reads it to tell
-- materials apart. Points stored before this version get 0 (unknown).

ALTER TABLE points ADD COLUMN polarity TINYINT NOT NULL DEFAULT 0;

-- v_points (version 1) lists its columns, so it is recreated to expose polarity; the new column
-- comes last so the earlier columns keep their positions. No other view reads v_points.
CREATE OR REPLACE VIEW v_points AS
SELECT p.survey_id, p.cart, p.seq, p.id AS point_id, p.rank, p.x_m, p.y_m, p.depth_m,
       p.twt_ns, p.amplitude, a.t_s, p.polarity
FROM points p
JOIN ascans a USING (survey_id, cart, seq);
