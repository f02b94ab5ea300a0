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
    Location.
  license:
    name: GPL-3.0-or-later
    identifier: GPL-3.0-or-later
servers:
  - url: http://127.0.0.1:8080
# No authentication yet: posedb binds to loopback by default.
security: []
tags:
  - name: models
    description: Uploaded parts, their analysis and pictures.
  - name: poses
    description: The stable poses of a part and their top views.
  - name: jobs
    description: Work in the persistent queue.
  - name: drops
    description: Drop tests that validate the computed poses in simulation.
  - name: system
    description: Health, metrics and this document.
paths:
  /v1/models:
    post:
      tags: [models]
      operationId: uploadModel
      summary: Upload a mesh and queue its poses job
      description: |
        The body is the mesh file itself, or multipart/form-data with the file in a part named
        `file`. The file is parsed (in a child process) before anything is stored, so a bad
        file is answered here. The same bytes with the same options return the model that
        exists already (200).
      parameters:
        - {name: name, in: query, schema: {type: string, maxLength: 200}, description: "Default: the multipart file name, or 'part'."}
        - {name: unit, in: query, schema: {type: string, enum: [mm, cm, m, in], default: mm}}
        - {name: format, in: query, schema: {type: string, examples: [stl]}, description: File format when the name or content does not tell.}
        - {name: density, in: query, schema: {type: number, exclusiveMinimum: 0, default: 7850}, description: 'kg/m^3: it changes mass and energies, never the poses.'}
        - {name: normal_tol_deg, in: query, schema: {type: number, minimum: 0, maximum: 45, default: 2}}
        - {name: min_tilt_deg, in: query, schema: {type: number, minimum: 0, exclusiveMaximum: 90, default: 1}}
        - {name: min_probability, in: query, schema: {type: number, minimum: 0, exclusiveMaximum: 1, default: 0}}
        - {name: max_poses, in: query, schema: {type: integer, minimum: 0, default: 0}, description: Keep the N most probable poses; 0 keeps all.}
        - {name: family_tilt_deg, in: query, schema: {type: number, minimum: 0, exclusiveMaximum: 90, default: 10}}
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
        schema: {type: string, enum: [shaded, mask, height], default: shaded}
        description: shaded (8-bit gray), mask (8-bit 0/255), height (16-bit, 0.01 mm per unit).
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
          content:
            application/octet-stream:
              schema: {type: string, format: binary}
        '304': {description: Not modified.}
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
  /healthz:
    get:
      tags: [system]
      operationId: health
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
      summary: This document
      responses:
        '200':
          description: OpenAPI 3.1.
          content:
            application/yaml:
              schema: {type: string}
components:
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
    Limit:
      name: limit
      in: query
      schema: {type: integer, minimum: 1, maximum: 500, default: 50}
    Offset:
      name: offset
      in: query
      schema: {type: integer, minimum: 0, default: 0}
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
    Mass:
      type: object
      required: [source, volume_mm3, mass_kg, center_of_mass_mm, inertia_kg_mm2]
      properties:
        source: {type: string, enum: [mesh, hull]}
        volume_mm3: {type: number}
        mass_kg: {type: number}
        center_of_mass_mm: {$ref: '#/components/schemas/Vector3'}
        inertia_kg_mm2: {$ref: '#/components/schemas/Matrix3'}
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
        options: {type: object}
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
    Pose:
      type: object
      required: [id, model_id, index, normal, transform, probability, com_height_mm, tilt_deg, support_area_mm2, support_polygon_mm, family_size, family_normals, symmetry_class, images]
      properties:
        id: {type: string, description: 'Global: {model_id}-p{index}.'}
        model_id: {type: string}
        index: {type: integer, description: Position in the model's list; stable.}
        normal: {$ref: '#/components/schemas/Vector3'}
        transform: {$ref: '#/components/schemas/Matrix4'}
        probability: {type: number, minimum: 0, maximum: 1}
        com_height_mm: {type: number}
        tilt_deg: {type: number}
        energy_barrier_mm: {type: number}
        energy_barrier_mj: {type: number}
        potential_energy_mj: {type: number}
        support_area_mm2: {type: number}
        support_polygon_mm: {type: array, items: {$ref: '#/components/schemas/Vector3'}}
        family_size: {type: integer, minimum: 1}
        family_normals: {type: array, items: {$ref: '#/components/schemas/Vector3'}}
        symmetry_class: {type: integer}
        images:
          type: object
          properties:
            shaded: {type: string}
            mask: {type: string}
            height: {type: string}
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
        probability: {type: number, description: The computed quasi-static probability.}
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
        tv_distance: {type: number}
        mean_simulated_s: {type: number}
        mean_steps: {type: number}
        seconds: {type: number}
        created_at: {type: string, format: date-time}
        links: {$ref: '#/components/schemas/DropLinks'}
    Health:
      type: object
      required: [status, database, workers]
      properties:
        status: {type: string, enum: [ok, degraded]}
        database: {type: string}
        workers: {type: integer}
        busy_workers: {type: integer}
        queue:
          type: object
          properties:
            queued: {type: integer}
            running: {type: integer}
