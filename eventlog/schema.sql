-- The dmpcsim event log: one SQLite file per run. Schema version 5 (3: every record stored once, in the
-- table of its kind; messages and events are views; 4: units in the names of theta and the
-- residuals, states.theta1_m_s, admm.primal_residual_m_s, ...; the cycle.end record; 5: the
-- counts of level 'states' stored in edge_counts, a column pair per message kind, with
-- message_counts a view of the same rows as the table of version 4).
-- Documented for readers in docs/EVENTLOG.md. Times are integer nanoseconds of virtual
-- time (run.time_unit = 'ns'); the views convert to seconds and name units in columns.
-- The writer executes the part before "-- @indexes" when it creates the file and the
-- rest after the run (bulk inserts are faster without indexes).

CREATE TABLE run (
  id              INTEGER PRIMARY KEY CHECK (id = 1),
  schema_version  INTEGER NOT NULL,
  scenario_name   TEXT,
  scenario_text   TEXT NOT NULL,      -- the effective scenario (overrides applied), text format
  seed            INTEGER NOT NULL,
  dmpcsim_version TEXT,
  git_revision    TEXT,
  build_type      TEXT,
  compiler        TEXT,
  started_at      TEXT,               -- UTC, ISO 8601 (wall clock; metadata only)
  ended_at        TEXT,
  status          TEXT NOT NULL CHECK (status IN ('running', 'finished', 'interrupted', 'failed')),
  error           TEXT,
  time_unit       TEXT NOT NULL DEFAULT 'ns',
  fingerprint     TEXT,
  events          INTEGER,
  summary_json    TEXT,              -- the run summary (docs/SUMMARY.md) once the run ended
  db_level        TEXT NOT NULL DEFAULT 'full' CHECK (db_level IN ('full', 'states', 'summary')),
                                     -- what the log keeps (docs/EVENTLOG.md, "Log levels")
  origin          TEXT NOT NULL DEFAULT 'run' CHECK (origin IN ('run', 'network-from-log', 'live'))
                                     -- what wrote it: dmpcsim run (or sweep), replay --network-from-log, or live
);

CREATE TABLE robots (
  robot    INTEGER PRIMARY KEY,
  x0_m     REAL NOT NULL,
  y0_m     REAL NOT NULL,
  radius_m REAL NOT NULL       -- r: a collision is a distance below 2r
);

-- phi on a regular grid covering the run's trajectories, written after the run, so that
-- readers can draw the curve phi = 0 without knowing its formula (a contour at level 0).
CREATE TABLE field_grid (
  ix  INTEGER NOT NULL,
  iy  INTEGER NOT NULL,
  x_m REAL NOT NULL,
  y_m REAL NOT NULL,
  phi REAL NOT NULL,
  PRIMARY KEY (iy, ix)
) WITHOUT ROWID;

CREATE TABLE message_kinds (
  kind INTEGER PRIMARY KEY,
  name TEXT NOT NULL
);

-- Receiver decisions, by code (receptions.fate).
CREATE TABLE fates (
  fate INTEGER PRIMARY KEY,     -- 0 delivered, 1 out_of_range, 2 random_loss, ...
  name TEXT NOT NULL
);

-- Storage. Each trace record is stored once, in the table of its kind: broadcasts
-- (msg.tx, and the msg.rx right after), arrivals (other msg.rx), states (plant.step),
-- admm (admm.iter), or records (every
-- other kind, and any record whose fields do not fit its typed table). All share one
-- sequence number (seq / event_seq: 0, 1, 2, ... in simulation order), the primary key of
-- each. The views below join them back: `events` is the whole record stream, exactly as
-- the engine emitted it, and `messages` one row per broadcast and per receiver decision.

CREATE TABLE records (
  seq    INTEGER PRIMARY KEY,
  t_ns   INTEGER NOT NULL,
  kind   TEXT NOT NULL,         -- cycle.begin, theta.apply, topology, msg.stale, ...
  robot  INTEGER,               -- the acting robot
  peer   INTEGER,               -- the other party
  a INTEGER, b INTEGER, c INTEGER, d INTEGER,
  detail TEXT,                  -- the cause (topology event), if any
  v0 REAL, v1 REAL, v2 REAL, v3 REAL, v4 REAL, v5 REAL
);

-- One row per broadcast, with its encoding, and the receiver decisions made right after
-- it at the same instant (in the paper scenario, all of them): their sequence numbers
-- are event_seq + 1, + 2, ... in order, and they are stored here, as JSON, because one
-- row per decision would be most of the writing. The view `receptions` lists them.
CREATE TABLE broadcasts (
  event_seq  INTEGER PRIMARY KEY,
  id         INTEGER NOT NULL,     -- message id (1, 2, ... in send order)
  t_ns       INTEGER NOT NULL,     -- send time
  kind       INTEGER NOT NULL,     -- see message_kinds
  src        INTEGER NOT NULL,
  cycle      INTEGER NOT NULL,
  iteration  INTEGER NOT NULL,
  size_bytes INTEGER NOT NULL,
  payload    BLOB,                 -- the serialized dmpc.wire.Envelope
  decisions  TEXT                  -- [[dst, fate], ...] of the decisions event_seq + 1, + 2, ..., or NULL
);

-- Every other receiver decision on a broadcast (after a delay, or not right after it).
CREATE TABLE arrivals (
  event_seq INTEGER PRIMARY KEY,
  tx_seq    INTEGER NOT NULL,      -- the broadcast: broadcasts.event_seq
  dst       INTEGER NOT NULL,
  fate      INTEGER NOT NULL,      -- see fates
  delay_ns  INTEGER NOT NULL       -- decision time - send time (the network's delay, if delivered)
);

-- Every receiver decision on a broadcast: arrivals and the decisions of broadcasts.
CREATE VIEW receptions AS
  SELECT event_seq, tx_seq, dst, fate, delay_ns FROM arrivals
  UNION ALL
  SELECT b.event_seq + 1 + j.key, b.event_seq, json_extract(j.value, '$[0]'), json_extract(j.value, '$[1]'), 0
  FROM broadcasts b, json_each(b.decisions) j
  ORDER BY 1;

-- The plant, sampled at every step (each MPC period, and when theta changes mid-period).
CREATE TABLE states (
  event_seq INTEGER PRIMARY KEY,
  t_ns      INTEGER NOT NULL,
  robot     INTEGER NOT NULL,
  x_m       REAL NOT NULL,
  y_m       REAL NOT NULL,
  theta1_m_s REAL NOT NULL,     -- applied until the next row of this robot
  theta2_m_s REAL NOT NULL,
  phi       REAL NOT NULL
);

-- One row per robot per completed ADMM iteration, clustered by (cycle, iteration, robot):
-- keyed lookups need no index, and rows arrive nearly in key order, so that keeping the
-- order costs the writer about as little as appending.
CREATE TABLE admm (
  cycle             INTEGER NOT NULL,
  iteration         INTEGER NOT NULL,
  robot             INTEGER NOT NULL,
  event_seq         INTEGER NOT NULL,
  t_ns              INTEGER NOT NULL,
  primal_residual_m_s REAL NOT NULL,  -- in theta's unit
  dual_residual_m_s   REAL NOT NULL,
  cost              REAL NOT NULL,
  status            INTEGER NOT NULL,  -- 0 optimal, 1 max_iterations, 2 numerical_error, 3 invalid_problem
  solver_iterations INTEGER NOT NULL,
  solve_time_s      REAL,              -- measured wall time (not reproducible)
  PRIMARY KEY (cycle, iteration, robot, event_seq)
) WITHOUT ROWID;

-- At log level 'states' (docs/EVENTLOG.md, "Log levels"), instead of broadcasts and
-- arrivals (empty then): the message records counted per MPC cycle (the message's own),
-- sender, receiver and fate, with the records and their bytes for each message kind;
-- out_of_range decisions (no neighbour: nothing sent or lost) per sender only. A key may
-- have more than one row (a decision made two cycles or more after its message was sent):
-- sum them. Empty at level 'full'. The view message_counts has a row per kind instead.
CREATE TABLE edge_counts (
  cycle           INTEGER NOT NULL,
  src             INTEGER NOT NULL,
  dst             INTEGER,             -- NULL: the broadcasts themselves, and out_of_range decisions
  fate            INTEGER,             -- see fates; NULL: the broadcasts
  beacons         INTEGER NOT NULL,    -- records of kind beacon (message_kinds 1) counted
  beacon_bytes    INTEGER NOT NULL,    -- their size_bytes, summed
  updates         INTEGER NOT NULL,    -- kind update (2)
  update_bytes    INTEGER NOT NULL,
  consensus       INTEGER NOT NULL,    -- kind consensus (3)
  consensus_bytes INTEGER NOT NULL
);

-- edge_counts with one row per kind that has records: per MPC cycle, kind, sender,
-- receiver and fate, as the table message_counts of schema version 4.
CREATE VIEW message_counts AS
  SELECT cycle, 1 AS kind, src, dst, fate, beacons AS messages, beacon_bytes AS bytes FROM edge_counts WHERE beacons > 0
  UNION ALL
  SELECT cycle, 2, src, dst, fate, updates, update_bytes FROM edge_counts WHERE updates > 0
  UNION ALL
  SELECT cycle, 3, src, dst, fate, consensus, consensus_bytes FROM edge_counts WHERE consensus > 0;

-- Scripted topology changes (also in records, as kind 'topology').
CREATE TABLE topology (
  t_ns      INTEGER NOT NULL,
  kind      TEXT NOT NULL,   -- link_down, link_up, node_crash, node_restart, partition, heal
  a         INTEGER,
  b         INTEGER,
  event_seq INTEGER NOT NULL
);

-- Every message record: a broadcast (dst NULL, fate 'sent', with the payload) or a
-- receiver decision (fate: delivered, out_of_range, random_loss, burst_loss, link_down,
-- node_down, queue_full, decode_error). message_rows is the same, unordered: the one
-- definition of a message record that messages, events and message_fates read.
CREATE VIEW message_rows AS
  SELECT event_seq, t_ns, id, kind, src, NULL AS dst, cycle, iteration, t_ns AS t_sent_ns, NULL AS t_recv_ns,
         size_bytes, 'sent' AS fate, NULL AS delay_s, payload
  FROM broadcasts
  UNION ALL
  SELECT r.event_seq, b.t_ns + r.delay_ns, b.id, b.kind, b.src, r.dst, b.cycle, b.iteration, b.t_ns,
         CASE WHEN r.fate = 0 THEN b.t_ns + r.delay_ns END, b.size_bytes, f.name,
         CASE WHEN r.fate = 0 THEN r.delay_ns * 1e-9 END, NULL
  FROM receptions r JOIN broadcasts b ON b.event_seq = r.tx_seq JOIN fates f ON f.fate = r.fate;

CREATE VIEW messages AS SELECT * FROM message_rows ORDER BY event_seq;

-- The whole record stream, as the engine emitted it (the fingerprint's input), in seq
-- order. A message record's integer fields are rebuilt from its columns: a = message id,
-- b = label (kind << 56 | cycle << 16 | iteration), c = size in bytes, d = send time
-- (msg.rx), v0 = delay [s] (delivered).
CREATE VIEW events AS
  SELECT seq, t_ns, kind, robot, peer, a, b, c, d, detail, v0, v1, v2, v3, v4, v5 FROM records
  UNION ALL
  SELECT event_seq, t_ns, CASE WHEN dst IS NULL THEN 'msg.tx' ELSE 'msg.rx' END, src, dst, id,
         (kind << 56) | (cycle << 16) | iteration, size_bytes, CASE WHEN dst IS NULL THEN 0 ELSE t_sent_ns END,
         CASE WHEN dst IS NULL THEN NULL ELSE fate END, delay_s, NULL, NULL, NULL, NULL, NULL
  FROM message_rows
  UNION ALL
  SELECT event_seq, t_ns, 'plant.step', robot, NULL, 0, 0, 0, 0, NULL, x_m, y_m, theta1_m_s, theta2_m_s, phi, NULL FROM states
  UNION ALL
  SELECT event_seq, t_ns, 'admm.iter', robot, NULL, cycle, iteration, solver_iterations, 0, NULL,
         primal_residual_m_s, dual_residual_m_s, cost, CAST(status AS REAL), NULL, NULL
  FROM admm
  ORDER BY 1;

CREATE VIEW trajectories AS
  SELECT t_ns / 1e9 AS t_s, robot, x_m, y_m, theta1_m_s, theta2_m_s, phi FROM states;

CREATE VIEW message_fates AS
  SELECT m.id AS message_id, k.name AS kind, m.src, m.dst, m.cycle, m.iteration,
         m.t_sent_ns / 1e9 AS t_sent_s, m.t_recv_ns / 1e9 AS t_recv_s, m.delay_s, m.size_bytes, m.fate
  FROM message_rows m LEFT JOIN message_kinds k ON k.kind = m.kind
  WHERE m.dst IS NOT NULL
  ORDER BY m.event_seq;

-- status: the solver status by name (agents::SolveStatus; admm.status is its code).
CREATE VIEW residuals AS
  SELECT cycle, iteration, robot, t_ns / 1e9 AS t_s, primal_residual_m_s, dual_residual_m_s,
         cost, CASE status WHEN 0 THEN 'optimal' WHEN 1 THEN 'max_iterations' WHEN 2 THEN 'numerical_error'
                           WHEN 3 THEN 'invalid_problem' ELSE 'unknown_' || status END AS status,
         solver_iterations, solve_time_s
  FROM admm;

-- Per robot and MPC cycle (docs/EVENTLOG.md, "Per-robot views"), from the records as
-- logged: one row per cycle.begin. A message is "expected" by a robot when the network
-- decided on it for that robot within range (any fate but out_of_range: the sender was a
-- neighbour); "received" when it was delivered; "lost" is the difference. Messages are
-- counted by the cycle they belong to. stale_received: delivered too late (msg.stale).
-- admm_iterations: admm.iter records of the cycle; end_reason: why its iterations ended
-- (cycle.end: n_max, solve_overrun, window_exhausted_update, window_exhausted_z,
-- window_exhausted_beacon, crashed); overrun: 1 if a solve overran the cycle
-- (end_reason solve_overrun), else 0; hit_deadline: 1 if theta was applied at or after
-- the cycle's end (whatever the reason), 0 if before, NULL if no theta was applied (the
-- robot crashed). The period is read from the cycle.begin times, which are
-- cycle * dt + beacon window exactly (integer nanoseconds).
CREATE VIEW robot_cycles AS
  WITH rx AS (  -- n decisions (level 'full': one per reception; 'states': message_counts)
    SELECT r.dst AS robot, b.cycle AS cycle, k.name AS kind, f.name AS fate, 1 AS n
    FROM receptions r JOIN broadcasts b ON b.event_seq = r.tx_seq
    JOIN message_kinds k ON k.kind = b.kind JOIN fates f ON f.fate = r.fate
    UNION ALL
    SELECT m.dst, m.cycle, k.name, f.name, m.messages
    FROM message_counts m JOIN message_kinds k ON k.kind = m.kind JOIN fates f ON f.fate = m.fate
  ), counts AS (
    SELECT robot, cycle,
           sum(n * (kind = 'beacon' AND fate <> 'out_of_range')) AS beacons_expected,
           sum(n * (kind = 'beacon' AND fate = 'delivered')) AS beacons_received,
           sum(n * (kind = 'update' AND fate <> 'out_of_range')) AS updates_expected,
           sum(n * (kind = 'update' AND fate = 'delivered')) AS updates_received,
           sum(n * (kind = 'consensus' AND fate <> 'out_of_range')) AS z_expected,
           sum(n * (kind = 'consensus' AND fate = 'delivered')) AS z_received
    FROM rx GROUP BY robot, cycle
  ), begins AS (
    SELECT robot, a AS cycle, b AS neighbours, t_ns FROM records WHERE kind = 'cycle.begin'
  ), period AS (
    SELECT CASE WHEN max(cycle) > min(cycle) THEN (max(t_ns) - min(t_ns)) / (max(cycle) - min(cycle)) END AS dt_ns
    FROM begins WHERE robot = (SELECT min(robot) FROM begins)
  ), iters AS (
    SELECT robot, cycle, count(*) AS n FROM admm GROUP BY robot, cycle
  ), applied AS (
    SELECT robot, a AS cycle, t_ns FROM records WHERE kind = 'theta.apply'
  ), stale AS (
    SELECT robot, a AS cycle, count(*) AS n FROM records WHERE kind = 'msg.stale' GROUP BY robot, a
  ), ends AS (
    SELECT robot, a AS cycle, detail AS reason FROM records WHERE kind = 'cycle.end'
  )
  SELECT g.robot, g.cycle, g.t_ns / 1e9 AS t_neighbours_s, g.neighbours,
         coalesce(c.beacons_expected, 0) AS beacons_expected, coalesce(c.beacons_received, 0) AS beacons_received,
         coalesce(c.updates_expected, 0) AS updates_expected, coalesce(c.updates_received, 0) AS updates_received,
         coalesce(c.z_expected, 0) AS z_expected, coalesce(c.z_received, 0) AS z_received,
         coalesce(c.beacons_expected - c.beacons_received + c.updates_expected - c.updates_received
                  + c.z_expected - c.z_received, 0) AS messages_lost,
         coalesce(st.n, 0) AS stale_received, coalesce(i.n, 0) AS admm_iterations,
         e.reason AS end_reason, CASE WHEN e.reason IS NOT NULL THEN e.reason = 'solve_overrun' END AS overrun,
         CASE WHEN a.t_ns IS NULL OR p.dt_ns IS NULL THEN NULL ELSE a.t_ns >= (g.cycle + 1) * p.dt_ns END AS hit_deadline
  FROM begins g
  LEFT JOIN counts c ON c.robot = g.robot AND c.cycle = g.cycle
  LEFT JOIN iters i ON i.robot = g.robot AND i.cycle = g.cycle
  LEFT JOIN applied a ON a.robot = g.robot AND a.cycle = g.cycle
  LEFT JOIN stale st ON st.robot = g.robot AND st.cycle = g.cycle
  LEFT JOIN ends e ON e.robot = g.robot AND e.cycle = g.cycle
  CROSS JOIN period p
  ORDER BY g.robot, g.cycle;

-- Per robot: its convergence time, from the run summary (per_robot, docs/SUMMARY.md);
-- empty until the run ended.
CREATE VIEW robot_convergence AS
  SELECT json_extract(p.value, '$.robot') AS robot, json_extract(p.value, '$.convergence_time_s') AS convergence_time_s
  FROM run, json_each(run.summary_json, '$.per_robot') p;

-- The shared radio channel (network.channel.mac dcf or tdma, docs/CHANNEL.md), read from
-- the records of its two kinds (added on 2026-12-24 without a version change: a log
-- without them simply has no rows). air_frames: one row per frame on the air, level
-- 'full' only; channel_cycles: per MPC cycle and robot, the channel as the robot sensed it
-- over [cycle dt, (cycle + 1) dt), levels 'full' and 'states'.
CREATE VIEW air_frames AS
  SELECT seq AS event_seq, robot AS src, a AS id, (b >> 56) & 255 AS kind, (b >> 16) & 4294967295 AS cycle,
         b & 65535 AS iteration, c AS t_start_ns, t_ns AS t_end_ns, d AS bytes_on_air,
         CAST(v0 AS INTEGER) AS backoff_slots, CAST(v1 AS INTEGER) AS reached, CAST(v2 AS INTEGER) AS lost_to_traffic
  FROM records WHERE kind = 'air.frame';

CREATE VIEW channel_cycles AS
  SELECT a AS cycle, robot, t_ns, b AS busy_ns, v0 AS busy_fraction, c AS frames_sent, d AS frames_collided,
         CAST(v1 AS INTEGER) AS rx_lost_to_traffic
  FROM records WHERE kind = 'channel.sample';

-- @indexes
-- Every table but admm is in simulation order by its primary key. After the run: states
-- by robot (trajectories). For keyed lookups over the message tables, add one yourself:
--   CREATE INDEX arrivals_dst ON arrivals(dst, fate);
CREATE INDEX states_robot ON states(robot, t_ns);
