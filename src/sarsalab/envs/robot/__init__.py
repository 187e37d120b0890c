"""The robot world of thesis chapter 4 and appendix A.2, as compiled kernels.

Where things are
----------------
``layout``   the constants: stream ids, sizes, actions, outcomes, the indices of ``wp`` / ``meta``
``records``  ``World(wp, meta, segs, circs, bounds)`` and ``Body(pose, raw)``, what the kernels take
``kernels``  compiled: ``generate_room``, ``observe`` (``sense`` + ``encode``), ``move``,
             ``move_real``, ``final_payoff``; the geometry ``ray``, ``clearance``, ``free_place``
``rooms``    fixed rooms from JSON files (figs. 4.11-4.12), the built-in rooms
``world``    ``RobotWorld``: the validated options, which build the records
``gym_env``  ``RobotEnv``, the Gymnasium face (``sarsalab/Robot-v0``)

The crash test is ``kernels._land`` (called by ``move`` and ``move_real``); the goal
angle's damaged sensor is in ``kernels.sense``, its coding in ``kernels.encode``.

Geometry
--------
The room is the square ``[0, size]^2`` with x to the right and y up; angles are radians,
counter-clockwise positive, headings kept in ``[0, 2 pi)``.  The walls are the square's
four sides, handled analytically (they are not stored as segments).  Obstacles are polygon
edges (``segs``, one row ``x1, y1, x2, y2`` an edge) and circles (``circs``, ``x, y, r``).
Polygon edges are grouped: group ``g`` of ``meta`` holds a circle that contains the
polygon (its bounding circle) and the index one past its last edge, so that a ray or a
distance query skips every polygon whose circle it cannot reach.  ``bounds`` holds the
circles used by the start rule and the free-place test.

Room generation (A.2.1, exactly as NOTES.md reads it)
-----------------------------------------------------
The ROOMS stream (id 0) alone is drawn, in this order:

1. The goal, uniform in ``[0, size]^2`` (x then y).  It takes part in the spacing rule as a
   circle of radius 0, so no obstacle covers it.
2. For each of ``n_obstacles`` obstacles: a centre uniform in
   ``[r_max + gap, size - r_max - gap]`` per axis (so the bounding circle stays ``gap``
   inside the walls; ``RobotWorld.centres`` ``inside``, the default; ``literal`` reads
   A.2.1's "[d_size - 2(r_max + d_gap)] + d_gap" as printed, ``[gap, size - 2 r_max -
   gap]``, [2, 28] in the training room, where an obstacle may cross the lower walls);
   ``r_allowed = min(r_max, min_n (d_n - r_n - gap))`` over the goal and the circles
   placed so far; if ``r_allowed < r_min`` the centre is drawn again;
   otherwise the radius is uniform in ``[r_min, r_allowed]``.  Polygon worlds then draw
   the vertices: ``theta_0 ~ U[0, pi]``, ``theta_{n+1} = theta_n + U(0, 2 pi / 3)``, stop
   at 4 vertices or when ``theta_n`` passes ``theta_0 + 2 pi`` (that vertex is dropped;
   with steps below ``2 pi / 3`` it never happens, so every polygon has 4 vertices); the
   vertices are the points of the bounding circle at those angles, in counter-clockwise
   order, so the polygon is convex.  The circle world uses the bounding circles themselves
   as the obstacles.
3. The start: uniform points in the room until one is more than ``gap`` from every
   bounding circle and from the walls (:func:`free_place`); then the heading,
   uniform in ``[0, 2 pi)``.

Attempts cap: a centre is drawn at most ``MAX_TRIES`` (10,000) times per obstacle; if
none fits, the room keeps the obstacles placed so far (no further ones are tried) and
``meta[M_CAPPED]`` counts the event.  A free place (start, jump) or a new goal is drawn at
most ``MAX_TRIES`` times; if none qualifies, the candidate with the largest margin is used
and ``meta[M_CAPPED]`` is incremented.  With the thesis's parameters neither happens (the
tests generate thousands of rooms and check ``M_CAPPED == 0``).

World kinds: ``training`` (A.2.1: size 40, gap 2, r_max 5, r_min 2.5, 4 polygons),
``circles`` (section 4.4.3: size 100, r_max 10, 29 circles), ``big`` (fig. 4.12 top: '2.5
times the perimeter, increased obstacle density': size 100 and 40 polygons with the
training radii, i.e. one obstacle per 250 square units against one per 400 in the
training room) and ``file`` (a fixed room, :mod:`sarsalab.envs.robot.rooms`; the goal and
obstacles stay, each trial only draws the start: one of the file's start poses uniformly
at random, or the start rule if the file lists none).

Sensors
-------
Five rays at ``RANGE_ANGLES`` = -30, -15, 0, 15, 30 degrees from the heading give the exact
distance to the nearest polygon edge, circle or wall along the ray (``raw[0:5]``).
``raw[5]`` is the goal distance, ``raw[6]`` the goal angle ``psi = mod(phi - theta, 2 pi)``
in ``[0, 2 pi)`` with ``phi`` the direction of the goal (in ``[0, 2 pi)``) and ``theta`` the
heading; a goal to the left has ``psi`` in ``(0, pi)``.  The damaged sensor (4.4.1) drops
the mod: ``psi = phi - theta`` in ``(-2 pi, 2 pi)``.

Coding (A.4-A.6 as NOTES.md reads them)
---------------------------------------
Each value ``x`` feeds ``N`` units ``i_n = 1 / (1 + exp(w (x - b_n)))``, ``w = 4N/r``,
``b_n = (2n - 1) r / (2N)``, ``n = 1..N``: units come on as ``x`` gets small.  Because
``w b_n = 2 (2n - 1)`` whatever ``N`` and ``r``, every value costs one ``exp``:
``exp(w (x - b_n)) = exp(w x) exp(-2 (2n - 1))``.  The 26 inputs, in order:

* ``inputs[0:15]``: the five ranges (N = 3, r = 8: ``RobotWorld.range_r``, ``wp[W_RANGE_R]``;
  section 4.2's "sensitive to ranges of around half the width of the room" would be about
  20), sensor by sensor (-30 deg first), units ``n = 1, 2, 3`` of each;
* ``inputs[15:20]``: the goal distance (N = 5, r = 25);
* ``inputs[20:23]``: the left half of the angle, fed ``u_left`` (N = 3, r = pi);
* ``inputs[23:26]``: the right half, fed ``u_right``.

A.2 says only that "pi - psi was fed into 3 inputs and psi - pi into another 3", and that
facing the goal switches every angle input off; ``RobotWorld.angle_coding`` names the
readings (``W_CODING``):

* ``clamped`` (NOTES.md's, the default until issue 12; runs stored before load with it):
  ``u_left = pi - psi`` for ``psi`` in ``[0, pi]``, else ``pi``; ``u_right = psi - pi``
  for ``psi`` in ``[pi, 2 pi)``, else ``pi``.  Facing the goal gives six angle units near
  0, a goal straight behind six near 1, and the damaged sensor's ``psi < 0`` reads
  *exactly* as facing the goal;
* ``branch``: ``u_left = pi - psi`` for every ``psi <= pi``, negative values included (so a
  damaged ``psi < 0`` gives ``u_left > pi``: "very similar" to facing the goal, not the
  same); ``u_right`` as clamped.  The normal sensor's inputs are those of ``clamped``;
* ``unclamped`` (the default, ``ANGLE_DEFAULT``, since issue 24's scored final of
  docs/readings.md): both halves unclamped outside ``[0, 2 pi)``: ``u_left`` as branch and
  ``u_right = psi - pi`` also for ``psi < 0`` (there ``u_right < -pi``: the right half
  fully on).  The normal sensor's inputs are those of ``clamped``;
* ``literal`` (issue 12's default, no longer a candidate: it contradicts A.2's sentence
  that facing the goal switches every angle input off): ``u_left = pi - psi`` and
  ``u_right = psi - pi`` whatever ``psi``, for both sensors: facing the goal from its left
  (``psi`` just above 0) switches the right half on, from its right (``psi`` just below
  2 pi) the left half.

Dynamics (one step)
-------------------
Actions ``a = 3 m + k``: ``k = 0`` turns +15 degrees (left), ``k = 1`` keeps the heading,
``k = 2`` turns -15 degrees (right); ``m = 0`` then moves ``d`` = 0.9 along the new heading,
``m = 1`` stays.  A.2 does not say which comes first: ``RobotWorld.turn_order`` ``turn-first``
(the default, NOTES.md's) turns and then moves along the new heading, ``move-first``
moves along the old heading and then turns (the crash and goal tests are made at the end
of the step either way, the forward test along the direction moved).  Action 4 (stay, no
turn) is never useful.  ``JUMP`` (6, optional) puts the robot on a free place (the start
rule, drawn from the EVENTS stream), heading kept.

1. Turn, then compute the end position (move-first: the end position along the old heading).
2. Goal test first: an end position within ``W_GOAL_R`` (1) of the goal, distance ``<=``,
   is GOAL and the robot moves there.
3. Crash test, ``W_CRASH`` (A.2: "crashed if within 1 unit of an obstacle"; section 4.2: a
   trial runs "until an action results in a collision"; which test the thesis's simulator
   made is not said, so ``RobotWorld.crash`` names the readings), radius ``W_CRASH_R``
   (``RobotWorld.crash_radius``, ``CRASH_RADIUS_DEFAULT`` = 0.5 by default since issue 24's
   scored final; 1, A.2's unit, for every run and file made before):

   * forward (NOTES.md's, the default before issue 12): a forward move crashes when the
     range straight ahead along the new heading is less than ``d + W_CRASH_R`` (1.9).
     The robot then does *not* move (it keeps its new heading): it stops short of what it
     would have run into, so the crash payoff is taken where it stood.  Turning or staying
     never crashes, and since a move is always shorter than the free range ahead, the
     robot never enters an obstacle or leaves the room.
   * proximity: any end position whose clearance (distance to the nearest edge, circle or
     wall) is less than ``W_CRASH_R`` is a crash, whatever the action (side-swipes count);
     the robot moves to the end position and the payoff is taken there.
   * obstacles: an end position closer than ``W_CRASH_R`` to an obstacle (polygon edge or
     circle) is a crash; the room's walls count only when the end position is outside
     the room.  The robot moves there.
   * swept: as obstacles, for the whole move segment from the start to the end position
     (a move that passes an obstacle's corner within the radius crashes even if it ends
     clear of it); a jump or a turn on the spot is tested at its end position.
   * rays (the default, ``CRASH_DEFAULT``): one of the five range rays at the end pose
     (position and new heading) reading less than ``W_CRASH_R`` is a crash (so, at radius
     1, a turn on the spot towards a wall 0.9 ahead crashes: the "wall beside the robot
     that has fallen behind its forward sensor arc" of section 4.4.5).  The robot moves
     there.
   * moving-rays, moving-swept (issue 24): rays and swept for a step that moves forward;
     a turn or a stay on the spot (and a jump) never crashes.

4. Otherwise the robot moves and the outcome is RUNNING.  TIMEOUT is the caller's
   decision (``max_steps``, 200).

Real-valued actions (chapter 5)
-------------------------------
``RobotWorld.task`` names the action set: ``"discrete"`` (the six actions above),
``"steering"`` (a steering angle in ``[-TURN_MAX, TURN_MAX]``, ``TURN_MAX`` = 15 degrees,
speed fixed at ``d``) or ``"vector"`` (angle as steering and speed in ``[0, d]``);
:func:`action_bounds` gives the ranges.  :func:`move_real` is one step of ``(turn, speed)``:
turn by ``turn``, then move ``speed`` along the new heading, with the same goal test and
crash tests as above, ``d`` replaced by ``speed`` in the forward test (a move with
``speed > 0`` crashes when the range ahead is less than ``speed + W_CRASH_R``; ``speed = 0``
never crashes there).  ``move`` is ``move_real`` with ``(+15, 0, -15)`` degrees and speed
``d`` or 0 (the same arithmetic, so the same numbers bit for bit), and JUMP as before.
The task is also ``wp[W_TASK]``; the kernels do not read it (the caller picks ``move`` or
``move_real``), it is there so that a compiled loop can branch on it.

Payoffs: GOAL 1; CRASH ``0.5 exp(-2 d_goal / size)``; TIMEOUT that plus 0.3; 0 otherwise.

The kernels take the records ``World`` (the parameter vector ``wp`` and the room arrays
``meta, segs, circs, bounds``, all float64) and ``Body`` (``pose = [x, y, heading]``,
``raw[7]``), an ``inputs[26]`` array and uint64[2] streams from :mod:`sarsalab._rng`; they
allocate nothing and slice nothing, so a learner's loop can call them with numba's
reference counting off.  The environment knows nothing about learners.
"""

from sarsalab.envs.robot import layout
from sarsalab.envs.robot.gym_env import RobotEnv
from sarsalab.envs.robot.kernels import (
    clearance,
    encode,
    final_payoff,
    free_place,
    generate_room,
    move,
    move_real,
    new_goal,
    observe,
    ray,
    sense,
)
from sarsalab.envs.robot.layout import *  # noqa: F403 (the constants are the package's API)
from sarsalab.envs.robot.records import Body, World, new_body, new_room_arrays, world_of
from sarsalab.envs.robot.rooms import (
    BUILTIN_ROOMS,
    Room,
    RoomError,
    builtin_room_path,
    load_room,
    room_from_dict,
)
from sarsalab.envs.robot.world import (
    FILE_GAP,
    KIND_DEFAULTS,
    RobotWorld,
    action_bounds,
    room_arrays_summary,
    room_polygons,
)

__all__ = [
    *layout.__all__,
    "BUILTIN_ROOMS",
    "FILE_GAP",
    "KIND_DEFAULTS",
    "Body",
    "RobotEnv",
    "RobotWorld",
    "Room",
    "RoomError",
    "World",
    "action_bounds",
    "builtin_room_path",
    "clearance",
    "encode",
    "final_payoff",
    "free_place",
    "generate_room",
    "load_room",
    "move",
    "move_real",
    "new_body",
    "new_goal",
    "new_room_arrays",
    "observe",
    "ray",
    "room_arrays_summary",
    "room_from_dict",
    "room_polygons",
    "sense",
    "world_of",
]
