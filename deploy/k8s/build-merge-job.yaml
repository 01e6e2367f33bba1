# Sharded graph build, step 2 of 2: joins /data/parts/*.mgpart (written by
# build-shards-job.yaml) into /data/graphs/clips.graph. The merge checks that the parts
# are shards 0..N-1 of one build (same clips by checksum, same parameters) and refuses
# anything else, so applying it too early fails instead of writing a partial graph.
apiVersion: batch/v1
kind: Job
metadata:
  name: mograph-build-merge
  labels: {app.kubernetes.io/name: mograph, app.kubernetes.io/component: build-merge}
spec:
  completions: 1
  backoffLimit: 2
  template:
    metadata:
      labels: {app.kubernetes.io/name: mograph, app.kubernetes.io/component: build-merge}
    spec:
      restartPolicy: Never
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}
      containers:
        - name: build-merge
          image: mograph:latest
          imagePullPolicy: IfNotPresent
          args: [build, --merge, /data/parts, --out, /data/graphs/clips.graph]
          resources:
            requests: {cpu: "2", memory: 2Gi}
            limits: {cpu: "2", memory: 4Gi}
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: mograph-data}
