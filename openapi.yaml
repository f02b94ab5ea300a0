openapi: 3.1.0
info:
  title: posedb
  version: 0.1.0
  summary: Stable poses of workpieces for robotic pick and place.
  description: |
    Upload the mesh of a part; posedb computes every stable pose it can rest in on a flat
    table, the probability of each, a 4x4 transform per pose and top-view images. Units are
    millimetres, degrees, kilograms, seconds. Matrices are 4 rows of 4 numbers, row-major.
    Errors are application/problem+json (RFC 9457). Long work answers 202 with the job's
    Location. Any request may be answered 503 (reason overloaded, with Retry-After) when
    every connection the server serves at once is taken and the wait list is full, 429
    (reason too_many_connections, with Retry-After) when the client's address holds the most
    connections one address may (--max-client-connections), and 400, 411, 413, 414, 415, 416,
    431 or 501 by the request firewall before its body is read. A request whose line and
    headers take longer than --head-timeout-s (5 s), or whose body comes slower than 16 KiB/s
    after 10 s, loses its connection. With --tls-cert the server speaks HTTPS only (TLS 1.2
    and 1.3): a plain HTTP request on its port is answered 400 (reason https_required) and
    reaches no route.
  license:
    name: GPL-3.0-or-later
    identifier: GPL-3.0-or-later
servers:
  - url: http://127.0.0.1:8080
    description: the default, plain HTTP on loopback
  - url: https://{host}:{port}
    description: posedb serve --tls-cert FILE --tls-key FILE (optionally --tls-client-ca FILE)
    variables:
      host: {default: localhost}
      port: {default: '8443'}
# API keys when the server runs with --auth on (the default when it binds to anything but
# loopback): as bearer tokens, or, from the dashboard, in the posedb_key cookie; without them
# on a single-user desk.
security:
  - apiKey: []
  - apiKeyCookie: []
  - {}
tags:
  - name: models
    description: Uploaded parts, their analysis and pictures.
  - name: poses
    description: The stable poses of a part and their top views.
  - name: jobs
    description: Work in the persistent queue.
  - name: drops
    description: Drop tests that validate the computed poses in simulation.
  - name: keys
    description: API keys and their roles (admins only).
  - name: cameras
    description: Cell cameras and their calibrations (pixels to table millimetres).
  - name: matching
    description: Which pose each part in a camera frame lies in, and where.
  - name: system
    description: Health, metrics and this document.
paths:
  /v1/models:
    post:
      tags: [models]
      operationId: uploadModel
      summary: Upload a mesh or a CAD file and queue its poses job
      description: |
        The body is the file itself, or multipart/form-data with the file in a part named
        `file`: a mesh (STL, OBJ, PLY, OFF, 3MF, glTF/GLB, ...) or a CAD file with a B-rep
        (STEP AP203/AP214/AP242 `.step`/`.stp`, IGES `.igs`/`.iges`, OpenCASCADE `.brep`), each
        recognised by its content. The file is parsed (in a child process) before anything is
        stored, so a bad file is answered here. The same bytes with the same options return the
        model that exists already (200).

        A CAD file is read in its own unit (the model's `unit`); `unit` applies only to a file
        that names none (BREP), and a `unit` that contradicts the file's is a warning. It is
        healed and sewn into a closed solid; its mass properties come exactly from the B-rep
        (`mass.source` = `brep`, the tessellation's own in `mass.mesh`), and it is tessellated
        with a linear deflection of 0.05% of its bounding-box diagonal (0.001 to 0.5 mm) and
        5 degrees, coarsened to at most 500,000 triangles. A file with several solids is 422
        `several_solids` unless `solid` or `solids=all` says what to take; a file with no
        closed solid (open shells, loose faces, even sewn) is 422 `no_closed_solid`, naming what
        it found ("1 open shell (5 faces), 4 free edges"), unless `open_shell=hull` takes it as
        an open mesh (hull mass properties, with a warning). The B-rep's planes give the poses'
        support planes exactly, and its cylinders and cones the rolling families' axes.
      parameters:
        - {name: name, in: query, schema: {type: string, maxLength: 200}, description: "Default: the multipart file name, or 'part'."}
        - {name: unit, in: query, schema: {type: string, enum: [mm, cm, m, in], default: mm}, description: "The file's length unit; a CAD file that names its own unit keeps it."}
        - {name: format, in: query, schema: {type: string, examples: [stl, step]}, description: File format when the name or content does not tell.}
        - {name: density, in: query, schema: {type: number, exclusiveMinimum: 0, default: 7850}, description: 'kg/m^3: it changes mass and energies, never the poses.'}
        - {name: normal_tol_deg, in: query, schema: {type: number, minimum: 0, maximum: 45, default: 2}}
        - {name: min_tilt_deg, in: query, schema: {type: number, minimum: 0, exclusiveMaximum: 90, default: 1}}
        - {name: min_probability, in: query, schema: {type: number, minimum: 0, exclusiveMaximum: 1, default: 0}}
        - {name: max_poses, in: query, schema: {type: integer, minimum: 0, default: 0}, description: Keep the N most probable poses; 0 keeps all.}
        - {name: family_tilt_deg, in: query, schema: {type: number, minimum: 0, exclusiveMaximum: 90, default: 10}}
        - {name: deflection_mm, in: query, schema: {type: number, exclusiveMinimum: 0, maximum: 100}, description: "CAD files: the tessellation's linear deflection (default 0.05% of the bounding-box diagonal, within 0.001 to 0.5 mm)."}
        - {name: angle_deg, in: query, schema: {type: number, exclusiveMinimum: 0, maximum: 90, default: 5}, description: "CAD files: the tessellation's angular deflection."}
        - {name: solid, in: query, schema: {type: integer, minimum: 1}, description: "CAD files with several solids: analyse the K-th (1-based)."}
        - {name: solids, in: query, schema: {type: string, enum: [all]}, description: "CAD files with several solids: take them all as one rigid part."}
        - {name: open_shell, in: query, schema: {type: string, enum: [hull]}, description: "CAD files with no closed solid: take the open faces as an open mesh, with the convex hull's mass properties (else 422 `no_closed_solid`)."}
        - {name: probability, in: query, schema: {type: string, enum: [drop, quasi-static], default: drop}, description: "What each pose's `probability` is: `drop`, the landing frequency under `protocol`, estimated by simulated drops until every pose's 95% interval is within +-0.01 (or the server's budget, 3 s by default, is spent); `quasi-static`, the capture regions of a part that rolls without momentum (exact, no simulation). Both are always given (`probability_quasi_static`)."}
        - {name: protocol, in: query, schema: {type: string, default: drop, examples: ['drop,height_mm:300,restitution:0.2', 'roll', 'toss,horizontal_speed_mm_s:1500']}, description: "The landing protocol: its kind, `drop` (the default), `toss` or `roll`, then optional `key:value` (or `key=value` with `=` encoded as %3D) pairs, comma-separated, over height_mm (release height of the lowest point), restitution, friction, max_spin_rad_s (spin at release, magnitude uniform up to this), horizontal_speed_mm_s and seed. Unnamed values are the kind's: drop 500 mm, no horizontal speed, spin up to 1 rad/s about a random axis, friction 0.5; toss 300 mm, 1000 mm/s, spin up to 10 rad/s about a random axis, friction 0.5; roll 10 mm, 500 mm/s, spin up to 60 rad/s about the horizontal axis across the speed (rolling forwards, as a hand rolls a die), friction 0.8; all restitution 0, seed 1. A bad value gives 400 naming the key. The drop and the roll both match a measured series of hand-rolled steel cuboids (bench/RESULTS.md, Landing frequencies)."}
      requestBody:
        required: true
        content:
          application/octet-stream:
            schema: {type: string, format: binary}
          multipart/form-data:
            schema:
              type: object
              required: [file]
              properties:
                file: {type: string, format: binary}
      responses:
        '202':
          description: Stored; the poses job is queued.
          headers:
            Location: {description: The job, schema: {type: string}}
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Upload'}
        '200':
          description: The same bytes with the same options were uploaded before.
          headers:
            Location: {description: The model, schema: {type: string}}
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Upload'}
        '400': {$ref: '#/components/responses/Problem'}
        '413': {$ref: '#/components/responses/Problem'}
        '415': {$ref: '#/components/responses/Problem'}
        '422': {$ref: '#/components/responses/Problem'}
    get:
      tags: [models]
      operationId: listModels
      summary: List models, newest first
      parameters:
        - $ref: '#/components/parameters/Limit'
        - $ref: '#/components/parameters/Offset'
      responses:
        '200':
          description: A page of models.
          content:
            application/json:
              schema:
                type: object
                required: [models, total, limit, offset, next]
                properties:
                  models: {type: array, items: {$ref: '#/components/schemas/Model'}}
                  total: {type: integer}
                  limit: {type: integer}
                  offset: {type: integer}
                  next: {type: [string, 'null']}
        '400': {$ref: '#/components/responses/Problem'}
  /v1/models/{id}:
    parameters:
      - $ref: '#/components/parameters/ModelId'
    get:
      tags: [models]
      operationId: getModel
      summary: One model with its status, mesh report and mass properties
      responses:
        '200':
          description: The model.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Model'}
        '404': {$ref: '#/components/responses/Problem'}
    delete:
      tags: [models]
      operationId: deleteModel
      summary: Remove a model and everything derived from it
      description: Its unfinished jobs are canceled.
      responses:
        '204': {description: Removed.}
        '404': {$ref: '#/components/responses/Problem'}
  /v1/models/{id}/poses:
    parameters:
      - $ref: '#/components/parameters/ModelId'
    get:
      tags: [poses]
      operationId: listPoses
      summary: The model's poses, most probable first
      responses:
        '200':
          description: Poses (empty until the model is ready).
          content:
            application/json:
              schema:
                type: object
                required: [model_id, status, poses]
                properties:
                  model_id: {type: string}
                  status: {$ref: '#/components/schemas/ModelStatus'}
                  poses: {type: array, items: {$ref: '#/components/schemas/Pose'}}
        '404': {$ref: '#/components/responses/Problem'}
  /v1/models/{id}/poses/{index}:
    parameters:
      - $ref: '#/components/parameters/ModelId'
      - $ref: '#/components/parameters/PoseIndex'
    get:
      tags: [poses]
      operationId: getPose
      summary: One pose
      responses:
        '200':
          description: The pose.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Pose'}
        '404': {$ref: '#/components/responses/Problem'}
  /v1/models/{id}/poses/{index}/image.png:
    parameters:
      - $ref: '#/components/parameters/ModelId'
      - $ref: '#/components/parameters/PoseIndex'
      - name: kind
        in: query
        schema:
          type: string
          enum: [shaded, mask, height, bottom, gap-low, gap-high]
          default: shaded
        description: >-
          shaded (8-bit gray), mask (8-bit 0/255), height (16-bit, 0.01 mm per unit: the top
          surface above the table), bottom (16-bit, the same units: the part's underside in each
          pixel's column seen from below, 0 where it stands on the table; models computed before
          it was drawn have none), gap-low and gap-high (16-bit, the same units: the largest gap
          in each pixel's column of material, a window through a standing wall, from the top of
          the layer below it to the underside of the layer above; 0 and 0 where the column has
          none; models computed before they were drawn have neither).
    get:
      tags: [poses]
      operationId: getPoseImage
      summary: A top view of the pose (image +x = rest +x, image down = rest -y)
      responses:
        '200': {$ref: '#/components/responses/Png'}
        '304': {description: Not modified (If-None-Match matched the ETag).}
        '400': {$ref: '#/components/responses/Problem'}
        '404': {$ref: '#/components/responses/Problem'}
  /v1/models/{id}/overview.png:
    parameters:
      - $ref: '#/components/parameters/ModelId'
    get:
      tags: [models]
      operationId: getOverview
      summary: The model with each pose's support face coloured
      responses:
        '200': {$ref: '#/components/responses/Png'}
        '304': {description: Not modified.}
        '404': {$ref: '#/components/responses/Problem'}
  /v1/models/{id}/contact-sheet.png:
    parameters:
      - $ref: '#/components/parameters/ModelId'
    get:
      tags: [models]
      operationId: getContactSheet
      summary: Every pose's top view with its index and probability
      responses:
        '200': {$ref: '#/components/responses/Png'}
        '304': {description: Not modified.}
        '404': {$ref: '#/components/responses/Problem'}
  /v1/models/{id}/mesh:
    parameters:
      - $ref: '#/components/parameters/ModelId'
    get:
      tags: [models]
      operationId: getMesh
      summary: The original upload, byte for byte
      responses:
        '200':
          description: The file.
          headers:
            ETag: {description: 'The sha256 of the bytes, quoted.', schema: {type: string}}
            Content-Location: {$ref: '#/components/headers/BlobLocation'}
          content:
            application/octet-stream:
              schema: {type: string, format: binary}
        '304': {description: Not modified.}
        '404': {$ref: '#/components/responses/Problem'}
  /v1/blobs/{sha256}:
    parameters:
      - name: sha256
        in: path
        required: true
        schema: {type: string, pattern: '^[0-9a-f]{64}$'}
        description: >-
          The SHA-256 of the bytes, lower-case hex: a model's sha256, a render's sha256, or the
          Content-Location of its mesh or picture.
    get:
      tags: [models]
      operationId: getBlob
      summary: Stored bytes by their SHA-256 (an upload, a PNG), immutable
      description: >-
        Every upload, picture and match index is stored once under the SHA-256 of its bytes,
        however many models or poses show it. The bytes at this address never change, so it is
        served with Cache-Control immutable: a client or proxy may keep it without asking
        again. The named URLs (a pose's image.png, the mesh) revalidate every time and say
        which blob they served in Content-Location.
      responses:
        '200':
          description: The bytes (image/png for a PNG, application/octet-stream otherwise).
          headers:
            ETag: {description: 'The sha256, quoted.', schema: {type: string}}
            Cache-Control:
              description: public, max-age=31536000, immutable
              schema: {type: string}
          content:
            image/png:
              schema: {type: string, format: binary}
            application/octet-stream:
              schema: {type: string, format: binary}
        '304': {description: Not modified (If-None-Match matched the ETag).}
        '404': {$ref: '#/components/responses/Problem'}
  /v1/models/{id}/drops:
    parameters:
      - $ref: '#/components/parameters/ModelId'
    post:
      tags: [drops]
      operationId: queueDropTest
      summary: Queue a drop test of a ready model
      description: |
        Drops the part N times from random orientations onto a plane (Bullet) and matches each
        rest orientation to a computed pose. Every field is optional. 409 model_not_ready while
        the poses are still being computed, 409 drop_jobs_pending when the model already has 4
        unfinished drop tests. The job's result names the drop run (result.drop_id).
      requestBody:
        required: false
        content:
          application/json:
            schema: {$ref: '#/components/schemas/DropParams'}
      responses:
        '202':
          description: The queued job.
          headers:
            Location: {description: The job., schema: {type: string}}
          content:
            application/json:
              schema:
                type: object
                required: [job]
                properties:
                  job: {$ref: '#/components/schemas/Job'}
        '400': {$ref: '#/components/responses/Problem'}
        '404': {$ref: '#/components/responses/Problem'}
        '409': {$ref: '#/components/responses/Problem'}
    get:
      tags: [drops]
      operationId: listDropTests
      summary: The model's finished drop tests, newest first
      responses:
        '200':
          description: Summaries without the per-pose tables.
          content:
            application/json:
              schema:
                type: object
                required: [model_id, drops]
                properties:
                  model_id: {type: string}
                  drops: {type: array, items: {$ref: '#/components/schemas/DropSummary'}}
        '404': {$ref: '#/components/responses/Problem'}
  /v1/drops/{id}:
    parameters:
      - $ref: '#/components/parameters/DropId'
    get:
      tags: [drops]
      operationId: getDropTest
      summary: A drop test's per-pose frequencies against the computed probabilities
      responses:
        '200':
          description: The result.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/DropResult'}
        '404': {$ref: '#/components/responses/Problem'}
  /v1/drops/{id}.csv:
    parameters:
      - $ref: '#/components/parameters/DropId'
    get:
      tags: [drops]
      operationId: getDropTestCsv
      summary: The per-pose table as CSV (RFC 4180)
      description: |
        Header kind,pose_index,normal_x,normal_y,normal_z,count,frequency,ci95_lo,ci95_hi,probability;
        one "pose" row per computed pose, one "unmatched" row per cluster of rest orientations
        no computed pose explains.
      responses:
        '200':
          description: The table.
          content:
            text/csv:
              schema: {type: string}
        '404': {$ref: '#/components/responses/Problem'}
  /v1/drops/{id}/landing.png:
    parameters:
      - $ref: '#/components/parameters/DropId'
    get:
      tags: [drops]
      operationId: getLandingMap
      summary: The part's overview coloured by how often each pose was landed on
      responses:
        '200': {$ref: '#/components/responses/Png'}
        '304': {description: Not modified.}
        '404': {$ref: '#/components/responses/Problem'}
  /v1/jobs:
    get:
      tags: [jobs]
      operationId: listJobs
      summary: Jobs, newest first
      parameters:
        - $ref: '#/components/parameters/Limit'
        - $ref: '#/components/parameters/Offset'
        - {name: model_id, in: query, schema: {type: string}}
      responses:
        '200':
          description: A page of jobs.
          content:
            application/json:
              schema:
                type: object
                required: [jobs, limit, offset]
                properties:
                  jobs: {type: array, items: {$ref: '#/components/schemas/Job'}}
                  limit: {type: integer}
                  offset: {type: integer}
        '400': {$ref: '#/components/responses/Problem'}
  /v1/jobs/{id}:
    parameters:
      - name: id
        in: path
        required: true
        schema: {type: string}
    get:
      tags: [jobs]
      operationId: getJob
      summary: A job with its state and progress
      responses:
        '200':
          description: The job.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Job'}
        '404': {$ref: '#/components/responses/Problem'}
    delete:
      tags: [jobs]
      operationId: cancelJob
      summary: Cancel a job
      description: A queued job is canceled at once; a running one at its next progress point (cancel_requested is true until then).
      responses:
        '200':
          description: The job as it is now.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Job'}
        '404': {$ref: '#/components/responses/Problem'}
        '409': {$ref: '#/components/responses/Problem'}
  /v1/keys:
    get:
      tags: [keys]
      operationId: listKeys
      summary: The API keys (never the keys themselves)
      responses:
        '200':
          description: Keys.
          content:
            application/json:
              schema:
                type: object
                required: [keys]
                properties:
                  keys: {type: array, items: {$ref: '#/components/schemas/ApiKey'}}
        '401': {$ref: '#/components/responses/Problem'}
        '403': {$ref: '#/components/responses/Problem'}
    post:
      tags: [keys]
      operationId: makeKey
      summary: Make a key; the response shows it this once
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              properties:
                role: {type: string, enum: [admin, engineer, camera], default: camera}
                name: {type: string}
      responses:
        '201':
          description: The key, with `key` shown only here.
          content:
            application/json:
              schema:
                allOf:
                  - {$ref: '#/components/schemas/ApiKey'}
                  - type: object
                    required: [key]
                    properties:
                      key: {type: string, description: 'Send it as "Authorization: Bearer <key>".'}
        '400': {$ref: '#/components/responses/Problem'}
        '401': {$ref: '#/components/responses/Problem'}
        '403': {$ref: '#/components/responses/Problem'}
  /v1/keys/{id}:
    parameters:
      - name: id
        in: path
        required: true
        schema: {type: string}
    delete:
      tags: [keys]
      operationId: revokeKey
      summary: Revoke a key (effective within seconds)
      responses:
        '204': {description: Revoked.}
        '401': {$ref: '#/components/responses/Problem'}
        '403': {$ref: '#/components/responses/Problem'}
        '404': {$ref: '#/components/responses/Problem'}
  /v1/cameras:
    get:
      tags: [cameras]
      operationId: listCameras
      summary: Every camera
      responses:
        '200':
          description: The cameras, oldest first.
          content:
            application/json:
              schema:
                type: object
                required: [cameras]
                properties:
                  cameras: {type: array, items: {$ref: '#/components/schemas/Camera'}}
    post:
      tags: [cameras]
      operationId: createCamera
      summary: Add a camera with its calibration
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/CameraInput'}
      responses:
        '201':
          description: Stored.
          headers:
            Location: {description: The camera, schema: {type: string}}
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Camera'}
        '400': {$ref: '#/components/responses/Problem'}
        '409': {$ref: '#/components/responses/Problem'}
  /v1/cameras/{camera_id}:
    parameters:
      - $ref: '#/components/parameters/CameraId'
    get:
      tags: [cameras]
      operationId: getCamera
      summary: One camera
      responses:
        '200':
          description: The camera.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Camera'}
        '404': {$ref: '#/components/responses/Problem'}
    put:
      tags: [cameras]
      operationId: putCamera
      summary: Replace a camera's calibration (or create the camera)
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/CameraInput'}
      responses:
        '200':
          description: Replaced.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Camera'}
        '201':
          description: Created.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Camera'}
        '400': {$ref: '#/components/responses/Problem'}
    delete:
      tags: [cameras]
      operationId: deleteCamera
      summary: Remove a camera and its background frame
      responses:
        '204': {description: Removed.}
        '404': {$ref: '#/components/responses/Problem'}
  /v1/cameras/{camera_id}/calibrate:
    parameters:
      - $ref: '#/components/parameters/CameraId'
    post:
      tags: [cameras]
      operationId: calibrateCamera
      summary: Calibrate the camera's table mapping from a chessboard image
      description: |
        The body is an image of a chessboard lying on the table. The table frame becomes the
        board's: its origin the inner corner nearest the image's top-left, x along its row, z up
        (right-handed seen from above). Corners are refined to sub-pixel precision.

        With the camera's intrinsics known (the default `mapping=perspective` then), the
        camera's pose over the board is estimated (cv::solvePnP) and stored as `X_CT`; the
        camera's mapping becomes `perspective`, and its height the pose's. Without intrinsics
        (or with `mapping=homography`) a homography from the (undistorted) corners to the board
        is stored. Either way the lens, T_cam_table and polarity are kept, and the measurement
        is stored as `calibration_report.table` and answered in `fit`: the reprojection error
        of the corners in pixels (`rms_px`, `max_px`: found against projected) and on the table
        (`rms_mm`, `max_mm`: found and back-projected onto the board against the board), and
        per corner where it was found (`corners_px`), where the fitted model projects it
        (`projected_px`) and their distance (`residuals_px`).
      parameters:
        - {name: cols, in: query, required: true, schema: {type: integer, minimum: 2, maximum: 100}, description: Inner corners per row.}
        - {name: rows, in: query, required: true, schema: {type: integer, minimum: 2, maximum: 100}, description: Inner corners per column.}
        - {name: square_mm, in: query, required: true, schema: {type: number, exclusiveMinimum: 0}}
        - {name: thickness_mm, in: query, schema: {type: number, minimum: 0, default: 0}, description: 'The board''s face lies this far above the table (perspective only).'}
        - {name: mapping, in: query, schema: {type: string, enum: [perspective, homography]}, description: 'Default: perspective when the camera has intrinsics, else homography.'}
      requestBody:
        required: true
        content:
          image/png:
            schema: {type: string, format: binary}
          image/jpeg:
            schema: {type: string, format: binary}
      responses:
        '200':
          description: The camera with its new mapping, and `fit` (as `calibration_report.table`).
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Camera'}
        '400': {$ref: '#/components/responses/Problem'}
        '404': {$ref: '#/components/responses/Problem'}
        '422':
          description: |
            The frame cannot be read (`undecodable_frame`), holds no such chessboard
            (`chessboard_not_found`), has another size than the lens was calibrated on
            (`frame_size`), or gives no pose (`pose`).
          content:
            application/problem+json:
              schema: {$ref: '#/components/schemas/Problem'}
  /v1/cameras/{camera_id}/intrinsics/calibrate:
    parameters:
      - $ref: '#/components/parameters/CameraId'
    post:
      tags: [cameras]
      operationId: calibrateCameraIntrinsics
      summary: Calibrate the camera's lens from several chessboard images
      description: |
        The body is multipart/form-data with one chessboard image per part (any field name;
        the file name, else the field name, names the frame in errors and in the report), at
        least 3 and at most 64 frames of one size; 8 or more views with the board tilted
        differently (20 to 40 degrees) and reaching the frame's corners calibrate best. The
        intrinsics and distortion (cv::calibrateCamera, Zhang's method) replace the camera's,
        and the measurement is stored as `calibration_report.intrinsics` and answered in `fit`.
        The table mapping is kept; its report, measured with the old lens, is marked `stale`:
        calibrate the table again.
      parameters:
        - {name: cols, in: query, required: true, schema: {type: integer, minimum: 2, maximum: 100}, description: Inner corners per row.}
        - {name: rows, in: query, required: true, schema: {type: integer, minimum: 2, maximum: 100}, description: Inner corners per column.}
        - {name: square_mm, in: query, required: true, schema: {type: number, exclusiveMinimum: 0}}
        - {name: coefficients, in: query, schema: {type: integer, enum: [4, 5, 8], default: 5}, description: 'Distortion terms: k1, k2, p1, p2 (4), + k3 (5), + k4, k5, k6 (8, rational).'}
        - {name: fix_aspect_ratio, in: query, schema: {type: boolean, default: false}, description: fx = fy.}
        - {name: zero_tangential, in: query, schema: {type: boolean, default: false}, description: p1 = p2 = 0.}
        - {name: width, in: query, schema: {type: integer, minimum: 1}, description: 'With height: the parts are raw 8-bit gray frames of this size.'}
        - {name: height, in: query, schema: {type: integer, minimum: 1}}
      requestBody:
        required: true
        content:
          multipart/form-data:
            schema:
              type: object
              additionalProperties: {type: string, format: binary}
      responses:
        '200':
          description: The camera with its new lens, and `fit` (as `calibration_report.intrinsics`).
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Camera'}
        '400': {$ref: '#/components/responses/Problem'}
        '404': {$ref: '#/components/responses/Problem'}
        '413': {$ref: '#/components/responses/Problem'}
        '415':
          description: The body is not multipart/form-data (`multipart_required`).
          content:
            application/problem+json:
              schema: {$ref: '#/components/schemas/Problem'}
        '422':
          description: |
            A frame cannot be read (`undecodable_frame`), holds no such chessboard
            (`chessboard_not_found`) or has another size than the first (`frame_size`): the
            problem names it in `frame` (its position from 0) and `frame_name`. Or the views
            give no lens (`calibration_failed`).
          content:
            application/problem+json:
              schema: {$ref: '#/components/schemas/FrameProblem'}
  /v1/cameras/{camera_id}/background:
    parameters:
      - $ref: '#/components/parameters/CameraId'
    put:
      tags: [cameras]
      operationId: putCameraBackground
      summary: Store the empty table as this camera sees it
      description: Frames of the same size are then segmented by their difference to it.
      requestBody:
        required: true
        content:
          image/png:
            schema: {type: string, format: binary}
      responses:
        '200':
          description: The camera, with `background`.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Camera'}
        '404': {$ref: '#/components/responses/Problem'}
        '422': {$ref: '#/components/responses/Problem'}
    delete:
      tags: [cameras]
      operationId: deleteCameraBackground
      summary: Forget the background frame
      responses:
        '204': {description: Removed.}
        '404': {$ref: '#/components/responses/Problem'}
  /v1/match:
    post:
      tags: [matching]
      operationId: matchFrame
      summary: Find the parts in a camera frame, their poses and places
      description: |
        The body is one frame: PNG, JPEG, PGM (or BMP, TIFF), or raw 8-bit gray pixels with
        `width` and `height`. Parts are segmented (dark on light, light on dark, or by the
        camera's background frame), each is classified into a model's pose and located to
        sub-pixel precision. `T_world = T_cam_table * Trans(x, y, 0) * Rz(theta) * T_pose`.
        Poses (or placements of one pose) that this view cannot tell apart are listed in
        `ambiguous_with` and `alternatives`, never guessed between. The match reads memory
        only; when every match slot is busy it answers 503 with Retry-After at once.
      parameters:
        - {name: camera, in: query, required: true, schema: {type: string}}
        - {name: model, in: query, schema: {type: string}, description: 'Match only these models (repeat, or comma-separated); default: every ready model.'}
        - {name: max_parts, in: query, schema: {type: integer, minimum: 1, maximum: 256, default: 16}}
        - {name: polarity, in: query, schema: {type: string, enum: [auto, dark_on_light, light_on_dark]}, description: "Default: the camera's."}
        - {name: width, in: query, schema: {type: integer, minimum: 1}, description: Raw frames only.}
        - {name: height, in: query, schema: {type: integer, minimum: 1}, description: Raw frames only.}
        - {name: outline, in: query, schema: {type: string, enum: ['1', '0', 'true', 'false'], default: '1'}, description: "Each part's `outline_px` (0: left out, and the `outline` time with it)."}
      requestBody:
        required: true
        content:
          image/png:
            schema: {type: string, format: binary}
          image/jpeg:
            schema: {type: string, format: binary}
          image/x-portable-graymap:
            schema: {type: string, format: binary}
          application/octet-stream:
            schema: {type: string, format: binary}
      responses:
        '200':
          description: The parts found.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/MatchResult'}
        '400': {$ref: '#/components/responses/Problem'}
        '404': {$ref: '#/components/responses/Problem'}
        '409': {$ref: '#/components/responses/Problem'}
        '413': {$ref: '#/components/responses/Problem'}
        '422': {$ref: '#/components/responses/Problem'}
        '503':
          description: Every match slot is busy; retry after the Retry-After seconds.
          headers:
            Retry-After: {description: Seconds, schema: {type: integer}}
          content:
            application/problem+json:
              schema: {$ref: '#/components/schemas/Problem'}
  /v1/models/{id}/match-index:
    parameters:
      - $ref: '#/components/parameters/ModelId'
    get:
      tags: [matching]
      operationId: getMatchIndex
      summary: The model's pose index as matching sees it
      description: Per pose its silhouette area, symmetry orders, and which poses it cannot be told apart from (by silhouette, and whether inner edges can), and its mirror images.
      responses:
        '200':
          description: The index.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/MatchIndex'}
        '404': {$ref: '#/components/responses/Problem'}
        '409': {$ref: '#/components/responses/Problem'}
  /healthz:
    get:
      tags: [system]
      operationId: health
      security: []
      summary: Liveness and database reachability
      responses:
        '200':
          description: Healthy.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Health'}
        '503':
          description: The database cannot be reached.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Health'}
  /metrics:
    get:
      tags: [system]
      operationId: metrics
      summary: Prometheus text metrics
      responses:
        '200':
          description: Request counts and latency histograms per route, job outcomes, queue depth.
          content:
            text/plain:
              schema: {type: string}
  /openapi.yaml:
    get:
      tags: [system]
      operationId: openapi
      security: []
      summary: This document
      responses:
        '200':
          description: OpenAPI 3.1.
          content:
            application/yaml:
              schema: {type: string}
components:
  securitySchemes:
    apiKey:
      type: http
      scheme: bearer
      description: |
        `posedb keys add --role admin|engineer|camera` or POST /v1/keys. Cameras may read and
        match, engineers upload, run drops and delete their own models, admins manage keys.
        Missing or bad keys get 401, a role that may not 403, a key over its rate 429 with
        Retry-After. Takes precedence over the posedb_key cookie when both are sent.
    apiKeyCookie:
      type: apiKey
      in: cookie
      name: posedb_key
      description: |
        The dashboard's way: the same API keys, kept by the browser in the cookie posedb_key
        (the dashboard asks for the key when the server answers 401, and sets it with
        SameSite=Strict). Only read when there is no Authorization header. A request that
        changes data (anything but GET, HEAD and OPTIONS) authenticated by this cookie and
        sent with an Origin other than the server's own gets 403 with type
        urn:posedb:problem:cross_site (a guard against cross-site request forgery). Scripts
        and cameras should send the Authorization header instead.
  parameters:
    ModelId:
      name: id
      in: path
      required: true
      schema: {type: string, pattern: '^[A-Za-z0-9_]+$'}
    PoseIndex:
      name: index
      in: path
      required: true
      schema: {type: integer, minimum: 0}
    DropId:
      name: id
      in: path
      required: true
      schema: {type: string, pattern: '^[A-Za-z0-9_]+$'}
    CameraId:
      name: camera_id
      in: path
      required: true
      schema: {type: string, pattern: '^[A-Za-z0-9_-]{1,64}$'}
    Limit:
      name: limit
      in: query
      schema: {type: integer, minimum: 1, maximum: 500, default: 50}
    Offset:
      name: offset
      in: query
      schema: {type: integer, minimum: 0, default: 0}
  headers:
    BlobLocation:
      description: >-
        /v1/blobs/{sha256}: the same bytes at their immutable, content-addressed address.
      schema: {type: string}
  responses:
    Problem:
      description: An error (RFC 9457).
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    Png:
      description: A PNG.
      headers:
        ETag: {description: 'The sha256 of the PNG, quoted.', schema: {type: string}}
        Content-Location: {$ref: '#/components/headers/BlobLocation'}
        X-Px-Per-Mm: {description: Scale of the image., schema: {type: number}}
        X-Origin-Px: {description: 'u0,v0: where the rest-frame origin falls.', schema: {type: string}}
      content:
        image/png:
          schema: {type: string, format: binary}
  schemas:
    Problem:
      type: object
      required: [type, title, status, detail]
      properties:
        type: {type: string, description: 'urn:posedb:problem:<reason>'}
        title: {type: string}
        status: {type: integer}
        detail: {type: string}
        error_id: {type: string, description: Quote it when reporting an internal error.}
    Vector3:
      type: array
      items: {type: number}
      minItems: 3
      maxItems: 3
    Matrix4:
      type: array
      description: 4 rows of 4 numbers, row-major; the last row is [0, 0, 0, 1].
      items:
        type: array
        items: {type: number}
        minItems: 4
        maxItems: 4
      minItems: 4
      maxItems: 4
    Matrix3:
      type: array
      items:
        type: array
        items: {type: number}
        minItems: 3
        maxItems: 3
      minItems: 3
      maxItems: 3
    ModelStatus:
      type: string
      enum: [queued, computing, ready, failed]
    Links:
      type: object
      additionalProperties: {type: string}
    ErrorSummary:
      type: [object, 'null']
      required: [title, detail]
      properties:
        title: {type: string}
        detail: {type: string}
        reason: {type: string}
    MeshReport:
      type: object
      required: [vertices, triangles, bodies, watertight, warnings]
      properties:
        format: {type: string}
        vertices: {type: integer}
        triangles: {type: integer}
        input_triangles: {type: integer}
        degenerate_triangles: {type: integer}
        bodies: {type: integer}
        boundary_edges: {type: integer}
        nonmanifold_edges: {type: integer}
        misoriented_edges: {type: integer}
        closed: {type: boolean}
        oriented: {type: boolean}
        watertight: {type: boolean}
        warnings: {type: array, items: {type: string}}
        brep: {$ref: '#/components/schemas/BrepReport'}
    BrepReport:
      type: object
      description: What a CAD file's B-rep tells beyond its tessellation (only for CAD files).
      required: [file_unit, solids, solid, closed_solid, faces, tessellation]
      properties:
        file_unit: {type: [string, 'null'], description: "The file's unit as it names it (millimetre, INCH, MM); null when it names none."}
        mm_per_file_unit: {type: [number, 'null']}
        solids: {type: integer, description: Closed solids in the file after healing and sewing.}
        solid: {type: integer, description: The solid analysed (1-based); 0 for all of them or none.}
        sewn_solids: {type: integer}
        open_shells: {type: integer}
        closed_solid: {type: boolean}
        diagonal_mm: {type: number, description: "The part's bounding-box diagonal."}
        faces:
          type: object
          properties:
            total: {type: integer}
            plane: {type: integer}
            cylinder: {type: integer}
            cone: {type: integer}
            sphere: {type: integer}
            torus: {type: integer}
            other: {type: integer}
        tessellation:
          type: object
          properties:
            deflection_mm: {type: number}
            angle_deg: {type: number}
            max_triangles: {type: integer}
            passes: {type: integer, description: More than 1 when a finer tessellation was over the budget and was coarsened.}
    Mass:
      type: object
      required: [source, volume_mm3, mass_kg, center_of_mass_mm, inertia_kg_mm2]
      properties:
        source: {type: string, enum: [mesh, hull, brep]}
        volume_mm3: {type: number}
        mass_kg: {type: number}
        center_of_mass_mm: {$ref: '#/components/schemas/Vector3'}
        inertia_kg_mm2: {$ref: '#/components/schemas/Matrix3'}
        mesh:
          type: object
          description: With source brep, the tessellation's own figures and their errors against the exact ones.
          properties:
            volume_mm3: {type: number}
            center_of_mass_mm: {$ref: '#/components/schemas/Vector3'}
            volume_error: {type: number, description: Relative (mesh / brep - 1).}
            com_error_mm: {type: number}
    Model:
      type: object
      required: [id, name, status, format, unit, sha256, size_bytes, pose_count, created_at, updated_at, options, error, mesh, hull, mass, equilibria, warnings, links]
      properties:
        id: {type: string}
        name: {type: string}
        status: {$ref: '#/components/schemas/ModelStatus'}
        format: {type: string}
        unit: {type: string}
        sha256: {type: string}
        size_bytes: {type: integer}
        pose_count: {type: integer}
        created_at: {type: string, format: date-time}
        updated_at: {type: string, format: date-time}
        options: {type: object, description: 'The options the model was computed with, `probability` and `protocol` included.'}
        probability: {type: string, enum: [drop, quasi-static], description: "What the poses' `probability` is (models stored before the landing estimate: quasi-static)."}
        protocol:
          description: The landing protocol of the estimate; null for quasi-static probabilities.
          oneOf:
            - {$ref: '#/components/schemas/Protocol'}
            - {type: 'null'}
        landing_estimate:
          description: How the landing estimate went; null for quasi-static probabilities or before the poses are computed.
          oneOf:
            - {$ref: '#/components/schemas/LandingEstimate'}
            - {type: 'null'}
        error: {$ref: '#/components/schemas/ErrorSummary'}
        mesh:
          oneOf:
            - {$ref: '#/components/schemas/MeshReport'}
            - {type: 'null'}
        hull:
          type: [object, 'null']
          properties:
            vertices: {type: integer}
            triangles: {type: integer}
            faces: {type: integer}
        mass:
          oneOf:
            - {$ref: '#/components/schemas/Mass'}
            - {type: 'null'}
        equilibria:
          type: [object, 'null']
          properties:
            stable: {type: integer}
            saddle: {type: integer}
            unstable: {type: integer}
            poincare_hopf: {type: boolean}
        warnings: {type: [array, 'null'], items: {type: string}}
        links: {$ref: '#/components/schemas/Links'}
    Protocol:
      type: object
      required: [type, height_mm, restitution, friction, max_spin_rad_s, horizontal_speed_mm_s, seed]
      properties:
        type: {type: string, enum: [drop, toss, roll], description: 'The kind: a drop or a toss spins the part about a random axis; a roll about the horizontal axis across its speed, forwards.'}
        height_mm: {type: number, description: Release height of the lowest point above the table.}
        restitution: {type: number}
        friction: {type: number}
        max_spin_rad_s: {type: number, description: 'Spin at release: magnitude uniform up to this, about a random axis (drop, toss) or rolling forwards (roll).'}
        horizontal_speed_mm_s: {type: number, description: Horizontal speed at release (a toss or a roll).}
        seed: {type: integer, description: 'Same seed, same estimate, unless the time budget stopped it.'}
    LandingEstimate:
      type: object
      required: [drops, matched, unmatched, max_half_width, stop, seconds]
      properties:
        drops: {type: integer, description: Drops simulated.}
        matched: {type: integer, description: Drops that came to rest in a computed pose (the denominator).}
        unmatched: {type: integer, description: Drops that came to rest elsewhere or not at all (left out).}
        max_half_width: {type: number, description: Half-width of the widest pose interval.}
        stop: {type: string, enum: [half_width, max_drops, budget], description: "Why it stopped: every half-width <= 0.01, the drop cap, or the time budget (only this stop depends on the machine's speed)."}
        seconds: {type: number}
    Pose:
      type: object
      required: [id, model_id, index, normal, transform, probability, probability_quasi_static, probability_ci95, com_height_mm, tilt_deg, support_area_mm2, support_polygon_mm, family_size, family_normals, symmetry_class, images]
      properties:
        id: {type: string, description: 'Global: {model_id}-p{index}.'}
        model_id: {type: string}
        index: {type: integer, description: Position in the model's list; stable.}
        normal: {$ref: '#/components/schemas/Vector3'}
        transform: {$ref: '#/components/schemas/Matrix4'}
        probability: {type: number, minimum: 0, maximum: 1, description: "How often the part lands in this pose: the landing frequency under the model's protocol (averaged over the pose's symmetry class), or the quasi-static capture region where the model asks for it. The list is sorted by it."}
        probability_quasi_static: {type: number, minimum: 0, maximum: 1, description: The capture region of the pose's face for a part that rolls without momentum.}
        probability_ci95:
          type: array
          description: 95% interval of `probability` (Wilson, of the symmetry class's landings); [p, p] where it is exact (quasi-static).
          items: {type: number}
          minItems: 2
          maxItems: 2
        com_height_mm: {type: number}
        tilt_deg: {type: number}
        energy_barrier_mm: {type: number}
        energy_barrier_mj: {type: number}
        potential_energy_mj: {type: number}
        support_area_mm2: {type: number}
        support_polygon_mm: {type: array, items: {$ref: '#/components/schemas/Vector3'}}
        family_size: {type: integer, minimum: 1}
        family_normals: {type: array, items: {$ref: '#/components/schemas/Vector3'}}
        family_axis:
          description: "A neutral family's rolling axis (unit, model frame): a CAD part's B-rep cylinder or cone axis exactly, else estimated from the members' normals. Null for a single face, and absent in poses stored before it."
          oneOf:
            - {$ref: '#/components/schemas/Vector3'}
            - {type: 'null'}
        symmetry_class: {type: integer}
        images:
          type: object
          properties:
            shaded: {type: string}
            mask: {type: string}
            height: {type: string}
            bottom: {type: string}
            gap-low: {type: string}
            gap-high: {type: string}
        render:
          type: object
          required: [width, height, px_per_mm, origin_px]
          properties:
            width: {type: integer}
            height: {type: integer}
            px_per_mm: {type: number}
            origin_px:
              type: array
              items: {type: number}
              minItems: 2
              maxItems: 2
    Job:
      type: object
      required: [id, type, state, progress, attempts, error, model_id, result]
      properties:
        id: {type: string}
        type: {type: string, enum: [poses, drops]}
        state: {type: string, enum: [queued, running, succeeded, failed, canceled]}
        progress: {type: number, minimum: 0, maximum: 1}
        attempts: {type: integer, description: Claims so far (retries and requeues after a lost worker).}
        failures: {type: integer, description: Attempts that ended in an error.}
        max_attempts: {type: integer, description: Failures allowed before the job fails.}
        cancel_requested: {type: boolean}
        error: {$ref: '#/components/schemas/ErrorSummary'}
        model_id: {type: [string, 'null']}
        params: {type: object}
        result: {type: [object, 'null']}
        created_at: {type: string, format: date-time}
        started_at: {type: [string, 'null'], format: date-time}
        finished_at: {type: [string, 'null'], format: date-time}
        links: {$ref: '#/components/schemas/Links'}
    Upload:
      type: object
      required: [model, job, created]
      properties:
        model: {$ref: '#/components/schemas/Model'}
        job: {$ref: '#/components/schemas/Job'}
        created: {type: boolean}
    DropParams:
      type: object
      additionalProperties: false
      properties:
        drops: {type: integer, minimum: 1, maximum: 1000000, default: 5000}
        height_mm: {type: number, minimum: 0, maximum: 100000, default: 500, description: Release height of the lowest point.}
        restitution: {type: number, minimum: 0, maximum: 1, default: 0}
        friction: {type: number, minimum: 0, maximum: 10, default: 0.5}
        seed: {type: integer, minimum: 0, default: 1, description: 'Same seed, same counts, whatever the number of threads.'}
        max_spin_rad_s: {type: number, minimum: 0, maximum: 1000, default: 1}
        horizontal_speed_mm_s: {type: number, minimum: 0, maximum: 100000, default: 0, description: Horizontal speed at release (a toss).}
        match_tol_deg: {type: number, exclusiveMinimum: 0, maximum: 45, default: 3}
        cluster_deg: {type: number, exclusiveMinimum: 0, maximum: 90, default: 10}
    Interval:
      type: array
      description: Wilson 95% interval of a frequency.
      items: {type: number}
      minItems: 2
      maxItems: 2
    DropPoseRow:
      type: object
      required: [pose_index, normal, count, frequency, ci95, probability]
      properties:
        pose_index: {type: integer}
        normal: {$ref: '#/components/schemas/Vector3'}
        count: {type: integer}
        frequency: {type: number}
        ci95: {$ref: '#/components/schemas/Interval'}
        probability: {type: number, description: "The pose's probability (the landing estimate under the model's protocol, or quasi-static)."}
        probability_quasi_static: {type: number, description: The pose's quasi-static capture region.}
    DropUnmatched:
      type: object
      required: [normal, count, frequency, ci95, spread_deg]
      properties:
        normal: {$ref: '#/components/schemas/Vector3'}
        count: {type: integer}
        frequency: {type: number}
        ci95: {$ref: '#/components/schemas/Interval'}
        spread_deg: {type: number}
    DropLinks:
      type: object
      required: [self, csv, landing, model, job]
      properties:
        self: {type: string}
        csv: {type: string}
        landing: {type: string}
        model: {type: string}
        job: {type: string}
    DropSummary:
      type: object
      required: [id, model_id, job_id, params, drops, type_i, type_ii, tv_distance, seconds, created_at, links]
      properties:
        id: {type: string}
        model_id: {type: string}
        job_id: {type: string}
        params: {$ref: '#/components/schemas/DropParams'}
        drops: {type: integer}
        type_i: {type: integer, description: Computed poses no drop landed on.}
        type_ii: {type: integer, description: Clusters of rest orientations no computed pose explains.}
        tv_distance: {type: number, description: Total variation distance of frequencies and probabilities.}
        seconds: {type: number}
        created_at: {type: string, format: date-time}
        links: {$ref: '#/components/schemas/DropLinks'}
    DropResult:
      type: object
      required: [id, model_id, job_id, params, drops, poses, unmatched, type_i, type_ii, tv_distance, seconds, links]
      properties:
        id: {type: string}
        model_id: {type: string}
        job_id: {type: string}
        params: {$ref: '#/components/schemas/DropParams'}
        drops: {type: integer}
        at_rest: {type: integer}
        not_at_rest: {type: integer, description: Drops still moving when the simulated time ran out.}
        moving: {type: integer}
        rolling: {type: integer}
        wobbling: {type: integer}
        poses_computed: {type: integer}
        poses_seen: {type: integer}
        poses: {type: array, items: {$ref: '#/components/schemas/DropPoseRow'}}
        unmatched: {type: array, items: {$ref: '#/components/schemas/DropUnmatched'}}
        type_i: {type: integer}
        type_ii: {type: integer}
        tv_distance: {type: number, description: "Total variation distance of the frequencies and the poses' `probability`."}
        tv_distance_quasi_static: {type: number, description: The same against `probability_quasi_static`.}
        mean_simulated_s: {type: number}
        mean_steps: {type: number}
        seconds: {type: number}
        created_at: {type: string, format: date-time}
        links: {$ref: '#/components/schemas/DropLinks'}
    ApiKey:
      type: object
      required: [id, name, role, prefix, created_at, revoked_at]
      properties:
        id: {type: string}
        name: {type: string}
        role: {type: string, enum: [admin, engineer, camera]}
        prefix: {type: string, description: The key's first characters.}
        created_at: {type: string, format: date-time}
        revoked_at: {type: [string, 'null'], format: date-time}
    Vector2:
      type: array
      items: {type: number}
      minItems: 2
      maxItems: 2
    Intrinsics:
      type: [object, 'null']
      description: |
        OpenCV's camera matrix, in pixels, with OpenCV's convention: pixel centres at integer
        coordinates (posedb's continuous pixel of a point is OpenCV's plus 0.5).
      required: [fx, fy, cx, cy]
      properties:
        fx: {type: number}
        fy: {type: number}
        cx: {type: number}
        cy: {type: number}
    FrameProblem:
      allOf:
        - {$ref: '#/components/schemas/Problem'}
        - type: object
          properties:
            frame: {type: integer, description: 'The frame''s position in the body, from 0.'}
            frame_name: {type: string}
    CameraModel:
      type: [object, 'null']
      description: What a perspective camera's pose implies (null for the other mappings).
      properties:
        centre_T: {$ref: '#/components/schemas/Vector3'}
        height_mm: {type: number, description: The camera centre's height above the table.}
        tilt_deg: {type: number, description: The optical axis's angle from straight down.}
        principal_point_T: {$ref: '#/components/schemas/Vector2'}
        mm_per_px: {type: number, description: Table mm per pixel at the principal point.}
    Reprojection:
      type: object
      description: How well one chessboard frame fits the table mapping it gave.
      properties:
        method: {type: string, enum: [chessboard_pose, chessboard, points], description: 'cv::solvePnP (perspective), a chessboard''s homography, a homography fitted to point pairs.'}
        measured_at: {type: string, format: date-time}
        pattern:
          type: object
          properties:
            cols: {type: integer}
            rows: {type: integer}
            square_mm: {type: number}
            thickness_mm: {type: number}
        frame:
          type: object
          properties:
            width: {type: integer}
            height: {type: integer}
        corners: {type: integer}
        points: {type: integer}
        square_px: {type: number, description: Mean square side in the image.}
        rms_px: {type: number, description: 'Corners found against the board''s corners projected through the fitted model (chessboard_pose and chessboard): the RMS of residuals_px.'}
        max_px: {type: number}
        corners_px:
          type: array
          description: 'Each inner corner as found (continuous frame pixels, distorted), from the origin corner row by row along x: cols x rows of them (chessboard_pose and chessboard).'
          items: {$ref: '#/components/schemas/Vector2'}
        projected_px:
          type: array
          description: The same corners of the board projected through the fitted model (frame pixels).
          items: {$ref: '#/components/schemas/Vector2'}
        residuals_px:
          type: array
          description: Per corner the distance between found and projected (px).
          items: {type: number, minimum: 0}
        rms_mm: {type: number, description: Corners found and back-projected onto the board against the board's corners.}
        max_mm: {type: number}
        origin_px:
          allOf: [{$ref: '#/components/schemas/Vector2'}]
          description: The origin corner's pixel (as found for chessboard_pose, undistorted for chessboard).
        stale: {type: boolean, description: The lens changed after this measurement; calibrate the table again.}
    LensReport:
      type: object
      description: How a lens calibration from several chessboard frames came out.
      properties:
        method: {type: string, enum: [chessboards]}
        measured_at: {type: string, format: date-time}
        pattern:
          type: object
          properties:
            cols: {type: integer}
            rows: {type: integer}
            square_mm: {type: number}
        frame:
          type: object
          properties:
            width: {type: integer}
            height: {type: integer}
        coefficients: {type: integer}
        rms_px: {type: number, description: Reprojection RMS over every corner of every frame.}
        max_frame_rms_px: {type: number}
        coverage: {type: number, description: Fraction of an 8 x 6 grid of frame cells that hold a corner.}
        std_dev:
          type: object
          description: Standard deviations of the estimates.
          properties:
            fx: {type: number}
            fy: {type: number}
            cx: {type: number}
            cy: {type: number}
            distortion: {type: array, items: {type: number}}
        frames:
          type: array
          items:
            type: object
            properties:
              frame: {type: integer}
              name: {type: string}
              rms_px: {type: number}
              tilt_deg: {type: number, description: The board's normal against the optical axis.}
              corners_px: {type: array, items: {$ref: '#/components/schemas/Vector2'}, description: 'The frame''s corners as found, in OpenCV''s order.'}
              projected_px: {type: array, items: {$ref: '#/components/schemas/Vector2'}, description: The board's corners projected through the new lens at this view's board pose.}
              residuals_px: {type: array, items: {type: number, minimum: 0}, description: Per corner the distance between found and projected; their RMS is rms_px (to OpenCV's single precision).}
    CalibrationReport:
      type: object
      description: How the lens and the table mapping were measured; null parts were given by hand. Read-only.
      properties:
        intrinsics: {oneOf: [{$ref: '#/components/schemas/LensReport'}, {type: 'null'}]}
        table: {oneOf: [{$ref: '#/components/schemas/Reprojection'}, {type: 'null'}]}
    CameraInput:
      type: object
      description: |
        Exactly one of `mm_per_px` (with `origin_px`: table point (x, y) is at pixel
        (u0 + x / mm_per_px, v0 - y / mm_per_px)), `homography` (image pixel to table mm),
        `points` (a homography is fitted to 4 or more pairs) or `X_CT` (a perspective camera,
        with `intrinsics`). The camera's read-only fields (`mapping`, `camera_model`,
        `calibration_report`) may be sent back as GET showed them; `mapping` must then agree.
      properties:
        id: {type: string, pattern: '^[A-Za-z0-9_-]{1,64}$', description: 'Default: generated.'}
        name: {type: string}
        mm_per_px: {type: number, exclusiveMinimum: 0}
        origin_px: {$ref: '#/components/schemas/Vector2'}
        homography: {$ref: '#/components/schemas/Matrix3'}
        points:
          type: array
          minItems: 4
          items:
            type: object
            required: [px, mm]
            properties:
              px: {$ref: '#/components/schemas/Vector2'}
              mm: {$ref: '#/components/schemas/Vector2'}
        intrinsics: {$ref: '#/components/schemas/Intrinsics'}
        distortion:
          type: [array, 'null']
          description: OpenCV's k1, k2, p1, p2[, k3[, k4, k5, k6]]; pixels are undistorted before the mapping.
          items: {type: number}
        X_CT:
          allOf: [{$ref: '#/components/schemas/Matrix4'}]
          description: |
            The table frame in the camera frame (OpenCV's camera axes: x right, y down, z along
            the optical axis; mm): p_camera = X_CT * p_table. The camera centre must be above
            the table and its optical axis point down to it.
        height_mm: {type: [number, 'null'], description: 'Camera height above the table, for the parallax of tall parts. With X_CT: the pose''s (leave it out, or give the same within 0.5 mm).'}
        T_cam_table: {$ref: '#/components/schemas/Matrix4'}
        polarity: {type: string, enum: [auto, dark_on_light, light_on_dark]}
        mapping: {type: string, enum: [scale, homography, perspective], description: Read-only.}
    Camera:
      type: object
      required: [id, name, T_cam_table, polarity, background, created_at, updated_at, links]
      properties:
        id: {type: string}
        name: {type: string}
        mapping: {type: string, enum: [scale, homography, perspective], description: 'Which of mm_per_px + origin_px, homography or X_CT maps pixels to the table.'}
        mm_per_px: {type: number}
        origin_px: {$ref: '#/components/schemas/Vector2'}
        homography: {$ref: '#/components/schemas/Matrix3'}
        X_CT: {$ref: '#/components/schemas/Matrix4'}
        intrinsics: {$ref: '#/components/schemas/Intrinsics'}
        distortion: {type: [array, 'null'], items: {type: number}}
        height_mm: {type: [number, 'null']}
        T_cam_table: {$ref: '#/components/schemas/Matrix4'}
        polarity: {type: string, enum: [auto, dark_on_light, light_on_dark]}
        camera_model: {$ref: '#/components/schemas/CameraModel'}
        calibration_report: {$ref: '#/components/schemas/CalibrationReport'}
        background:
          type: [object, 'null']
          properties:
            width: {type: integer}
            height: {type: integer}
            sha256: {type: string}
        fit:
          description: |
            In answers to a calibration only: how well it fits (PUT with points, POST
            /calibrate: a Reprojection; POST /intrinsics/calibrate: a LensReport).
          anyOf:
            - {$ref: '#/components/schemas/Reprojection'}
            - {$ref: '#/components/schemas/LensReport'}
        created_at: {type: string, format: date-time}
        updated_at: {type: string, format: date-time}
        links: {$ref: '#/components/schemas/Links'}
    MatchAlternative:
      type: object
      required: [model_id, pose_index, x_mm, y_mm, theta_deg, T_world, score]
      properties:
        model_id: {type: string}
        pose_index: {type: integer}
        x_mm: {type: number}
        y_mm: {type: number}
        theta_deg: {type: number}
        T_world: {$ref: '#/components/schemas/Matrix4'}
        score: {type: number}
    MatchPart:
      type: object
      required: [model_id, pose_index, x_mm, y_mm, theta_deg, symmetry_order, T_world, score, margin, ambiguous_with, bbox_px]
      properties:
        model_id: {type: string}
        pose_index: {type: integer}
        pose_id: {type: string}
        x_mm: {type: number, description: The pose's rest-frame origin (below the centre of mass) on the table.}
        y_mm: {type: number}
        theta_deg: {type: number, description: 'Modulo 360 / symmetry_order, in (-180 / order, 180 / order]; 0 for order 0.'}
        symmetry_order: {type: integer, minimum: 0, description: Rotations that leave the visible part unchanged (0 - every rotation).}
        silhouette_order: {type: integer, minimum: 0, description: Rotations that leave the silhouette unchanged.}
        T_world: {$ref: '#/components/schemas/Matrix4'}
        score: {type: number, minimum: 0, maximum: 1, description: Soft IoU of the placed silhouette and the frame's.}
        margin: {type: number, description: Score minus the best candidate the view can tell apart; 0 when ambiguous.}
        ambiguous: {type: boolean}
        ambiguous_with: {type: array, items: {type: integer}, description: Poses of the same model this view cannot tell apart.}
        alternatives: {type: array, items: {$ref: '#/components/schemas/MatchAlternative'}}
        bbox_px:
          type: array
          items: {type: integer}
          minItems: 4
          maxItems: 4
        area_mm2: {type: number}
        scale:
          type: number
          description: >-
            Apparent size over the expected one (square root of the areas): over the top
            view's where the camera's centre is unknown, over the silhouette predicted through
            the camera where it is known (then 1 up to shading and blur, not a free parameter).
        centroid_px: {$ref: '#/components/schemas/Vector2'}
        outline_px:
          type: array
          description: |
            The model's outline in this pose at (x_mm, y_mm, theta_deg), projected through the
            camera: a closed polygon (the last point does not repeat the first) of at most 200
            frame pixels [u, v] (continuous, distorted: the frame's own pixel grid, top-left
            corner (0, 0)), simplified to 0.5 px (more where the pose's template is coarser than
            the frame). Through a camera with a known centre it is the
            silhouette of the pose's height map seen from that centre (walls and top), else the
            footprint on the table. Left out with `outline=0`.
          minItems: 3
          maxItems: 200
          items: {$ref: '#/components/schemas/Vector2'}
    MatchResult:
      type: object
      required: [parts, timing_ms]
      properties:
        camera_id: {type: string}
        frame:
          type: object
          properties:
            width: {type: integer}
            height: {type: integer}
        polarity: {type: string, enum: [dark_on_light, light_on_dark]}
        parts: {type: array, items: {$ref: '#/components/schemas/MatchPart'}}
        unmatched:
          type: array
          items:
            type: object
            required: [bbox_px, reason]
            properties:
              bbox_px: {type: array, items: {type: integer}}
              area_mm2: {type: number}
              reason:
                type: string
                enum: [touches_border, touching, unknown_shape, no_candidate, low_score, low_contrast]
                description: >-
                  touching: the blob holds more than one part (it splits at a neck, or the best
                  fit leaves a part-sized area unexplained) and its pieces are not each
                  explained as one part; a pair the models explain is reported as two parts
                  instead. low_score: no model fits well enough, or the best fit predicts much
                  table where the frame shows none.
              best_score: {type: number}
        timing_ms:
          type: object
          description: Milliseconds per stage (read, wait, decode, outline, segment, measure, classify, match, total).
          additionalProperties: {type: number}
    MatchIndex:
      type: object
      required: [model_id, poses]
      properties:
        model_id: {type: string}
        format_version: {type: integer}
        poses:
          type: array
          items:
            type: object
            required: [pose_index, area_mm2, silhouette_order, symmetry_order, indistinguishable, mirror_images]
            properties:
              pose_index: {type: integer}
              area_mm2: {type: number}
              perimeter_mm: {type: number}
              centroid_mm: {$ref: '#/components/schemas/Vector2'}
              silhouette_order: {type: integer}
              symmetry_order: {type: integer}
              top_height_mm: {type: number}
              inner_edge_points: {type: integer}
              indistinguishable: {type: array, items: {type: integer}}
              inner_distinguishable: {type: array, items: {type: integer}}
              mirror_images: {type: array, items: {type: integer}}
              similar:
                type: array
                items:
                  type: object
                  properties:
                    pose_index: {type: integer}
                    difference_mm: {type: number}
    Health:
      type: object
      required: [status, database, workers, tls, plaintext_exposed]
      properties:
        status: {type: string, enum: [ok, degraded]}
        database: {type: string}
        workers: {type: integer}
        busy_workers: {type: integer}
        tls: {type: boolean, description: 'every connection speaks TLS (--tls-cert)'}
        plaintext_exposed:
          type: boolean
          description: >-
            plain HTTP on an address other machines can reach (not loopback): API keys and
            data cross the network unencrypted; the server logged a warning at start
        queue:
          type: object
          properties:
            queued: {type: integer}
            running: {type: integer}
