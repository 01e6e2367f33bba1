# Batch synthesis: an Indexed Job over /data/jobs/jobs.jsonl (one synthesize request body
# per line). Pod I runs the lines k with k mod 4 = I (`mograph batch`, index from
# JOB_COMPLETION_INDEX, count from --shard-count = completions) on the graph the merge
# Job wrote, into /data/batch: ID.bvh, ID.json and log.shard-I-of-4.jsonl. A pod that
# is retried skips the jobs that are already complete.
apiVersion: batch/v1
kind: Job
metadata:
  name: mograph-batch
  labels: {app.kubernetes.io/name: mograph, app.kubernetes.io/component: batch}
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimit: 8
  template:
    metadata:
      labels: {app.kubernetes.io/name: mograph, app.kubernetes.io/component: batch}
    spec:
      restartPolicy: OnFailure
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}
      containers:
        - name: batch
          image: mograph:latest
          imagePullPolicy: IfNotPresent
          env:
            - name: JOB_COMPLETION_INDEX
              valueFrom:
                fieldRef:
                  fieldPath: metadata.annotations['batch.kubernetes.io/job-completion-index']
          args: [batch, --graph, /data/graphs/clips.graph, --jobs, /data/jobs/jobs.jsonl,
                 --out, /data/batch, --shard-count, "4"]
          resources:
            requests: {cpu: "2", memory: 2Gi}
            limits: {cpu: "2", memory: 4Gi}
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: mograph-data}
