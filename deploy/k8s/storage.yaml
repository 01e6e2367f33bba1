# Volumes of the mograph workloads.
#   mograph-data   ReadWriteMany: clips (/data/clips), shard parts (/data/parts), built
#                  graphs (/data/graphs), batch jobs and outputs (/data/jobs, /data/batch);
#                  every Job pod mounts it at /data, so shards on different nodes share it.
#   mograph-store  ReadWriteOnce: the service's own store (`serve --data-dir`), graphs built
#                  through the HTTP API; one serve replica owns it.
# Sizes are for the 10 h benchmark set (~1.1 M frames: ~4 GB of BVH, ~1.5 GB graph);
# storageClassName is left to the cluster's default.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: mograph-data
  labels: {app.kubernetes.io/name: mograph}
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests:
      storage: 50Gi
---
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: mograph-store
  labels: {app.kubernetes.io/name: mograph}
spec:
  accessModes: [ReadWriteOnce]
  resources:
    requests:
      storage: 20Gi
