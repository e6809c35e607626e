# A sweep plan run past one machine: an Indexed Job whose pod I runs shard I of the plan
# with ckcm-sweep (no daemon, no network) and writes /sweep/shards/shard-I.jsonl on the
# shared volume of sweep-volume.yaml. docs/kubernetes.md has the whole procedure: make the
# plan (`ckcmctl sweep plan SPEC --shards 4 --out plan.json`), copy it to the volume,
# apply this Job, wait, copy the shards out, `ckcmctl sweep reduce DIR`.
#
# Needs Kubernetes 1.29 or newer (backoffLimitPerIndex and podReplacementPolicy are on by
# default from 1.29; backoffLimitPerIndex is GA in 1.33). .ci/run checks this file
# against the 1.29 and 1.37 schemas and the rules of .ci/k8s_manifests.py.
apiVersion: batch/v1
kind: Job
metadata:
  name: ckcm-sweep
  labels:
    app.kubernetes.io/name: ckcm
    app.kubernetes.io/component: sweep
spec:
  # Pod I gets JOB_COMPLETION_INDEX=I, which ckcm-sweep takes as its --shard.
  completionMode: Indexed
  # MUST equal the plan's shard count (`--shards N` of `ckcmctl sweep plan`): with fewer,
  # the shards above it never run and the reduce finds them missing; with more, the
  # extra pods fail (exit 64, no such shard) and fail the Job.
  completions: 4
  # Every shard at once; lower it to queue shards on a small cluster.
  parallelism: 4
  # A shard is deterministic, so a failure worth retrying is the node's (evicted, OOM
  # killed, a volume hiccup): each index gets 2 retries of its own, and one index that
  # still fails fails the Job at once (maxFailedIndexes 0): the reduce needs every shard,
  # so the remaining pods would only burn the cluster's time.
  backoffLimitPerIndex: 2
  maxFailedIndexes: 0
  # The Job-wide ceiling on failed pods, above what the per-index limit allows in total
  # (4 shards x 2 retries), so only the per-index limit ever decides.
  backoffLimit: 8
  podFailurePolicy:
    rules:
      # 64 is ckcm-sweep's bad usage or bad plan: every retry would fail alike.
      - action: FailJob
        onExitCodes:
          containerName: sweep
          operator: In
          values: [64]
      # A pod taken away by the cluster (preemption, drain, eviction) is not the
      # shard's failure and does not count against its retries.
      - action: Ignore
        onPodConditions:
          - type: DisruptionTarget
            status: "True"
  # A replacement pod starts only once the failed one has fully stopped, so two pods of
  # one index never write the same shard file at once (and it is the only value allowed
  # with a podFailurePolicy).
  podReplacementPolicy: Failed
  # The whole sweep, retries included, must end within 6 hours; a hung pod is stopped.
  activeDeadlineSeconds: 21600
  # The Job and its pods are deleted a day after it ends; the shards stay on the volume.
  ttlSecondsAfterFinished: 86400
  template:
    metadata:
      labels:
        app.kubernetes.io/name: ckcm
        app.kubernetes.io/component: sweep
    spec:
      # Never, not OnFailure: a failed shard is retried in a new pod, which the Job counts
      # against backoffLimitPerIndex and which podFailurePolicy can judge by its exit
      # code (both require Never); OnFailure would restart the container in place,
      # unseen by either.
      restartPolicy: Never
      automountServiceAccountToken: false
      enableServiceLinks: false
      securityContext:
        runAsNonRoot: true
        # The image's user ckcm (deploy/Dockerfile).
        runAsUser: 10001
        runAsGroup: 10001
        # The volume's files are group-owned by 10001, so the shards can be written.
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: sweep
          # The project's image (deploy/Dockerfile), pushed to a registry the cluster
          # pulls from: put its reference here.
          image: ckcm:0.1.0
          imagePullPolicy: IfNotPresent
          # The image's entrypoint is ckcmd; a shard needs ckcm-sweep alone.
          command: ["ckcm-sweep"]
          # --shard is not given: ckcm-sweep reads JOB_COMPLETION_INDEX.
          args:
            - --plan
            - /sweep/plan.json
            - --out
            - /sweep/shards
            - --workers
            - $(CKCM_SWEEP_WORKERS)
          env:
            # One worker per requested core: the CPU request read back, so the two can
            # never disagree.
            - name: CKCM_SWEEP_WORKERS
              valueFrom:
                resourceFieldRef:
                  containerName: sweep
                  resource: requests.cpu
                  divisor: "1"
          # Requests equal to limits, in whole cores: the pod is Guaranteed (the last to
          # be evicted) and, on a node with the static CPU manager, gets its cores to
          # itself. A point is a closed-loop run that records nothing, so a worker's
          # memory is small: a 16-point shard of 20 s runs on 2 workers peaked at 4.1 MiB
          # RSS; 512 MiB leaves room for large plans (docs/kubernetes.md).
          resources:
            requests:
              cpu: "2"
              memory: 512Mi
            limits:
              cpu: "2"
              memory: 512Mi
          securityContext:
            runAsNonRoot: true
            runAsUser: 10001
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
            seccompProfile:
              type: RuntimeDefault
          volumeMounts:
            - name: sweep
              mountPath: /sweep
            # The root filesystem is read-only; a small scratch /tmp for whatever needs one.
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: sweep
          persistentVolumeClaim:
            claimName: ckcm-sweep
        - name: tmp
          emptyDir:
            sizeLimit: 64Mi
