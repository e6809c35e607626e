# The shared volume of a sweep (sweep-job.yaml): /sweep/plan.json, written once before
# the Job starts, and /sweep/shards/, where every pod of the Job writes its shard. And a
# pod that mounts it for copying the plan in and the shards out (`kubectl cp` needs a
# running pod with tar, which the image has). docs/kubernetes.md shows the commands.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: ckcm-sweep
  labels:
    app.kubernetes.io/name: ckcm
    app.kubernetes.io/component: sweep
spec:
  # Pods of one Job on several nodes write at once: the storage class must offer
  # ReadWriteMany (NFS, CephFS or a cloud file store); leave storageClassName out for the
  # cluster's default, or name such a class.
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      # The plan and the result rows (points record no ticks unless the plan asks):
      # raise it for sweeps that do.
      storage: 1Gi
---
apiVersion: v1
kind: Pod
metadata:
  name: ckcm-sweep-files
  labels:
    app.kubernetes.io/name: ckcm
    app.kubernetes.io/component: sweep-files
spec:
  restartPolicy: Never
  automountServiceAccountToken: false
  enableServiceLinks: false
  securityContext:
    runAsNonRoot: true
    runAsUser: 10001
    runAsGroup: 10001
    fsGroup: 10001
    seccompProfile:
      type: RuntimeDefault
  # Gone after a day at most, even if forgotten.
  activeDeadlineSeconds: 86400
  containers:
    - name: files
      image: ckcm:0.1.0
      imagePullPolicy: IfNotPresent
      # Idle while `kubectl cp` and `kubectl exec` use it.
      command: ["sleep", "infinity"]
      resources:
        requests:
          cpu: 10m
          memory: 32Mi
        limits:
          cpu: 500m
          memory: 128Mi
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
  volumes:
    - name: sweep
      persistentVolumeClaim:
        claimName: ckcm-sweep
