/* The platform's floor for a periodic thread: SCHED_FIFO 60, clock_nanosleep to absolute
 * 1 ms deadlines on CLOCK_MONOTONIC, 15,000 periods; prints the wake-up latency percentiles.
 * Built and run by test/bench/bench_platform_floor.py when a C compiler is there (a minimal
 * cyclictest; the real one is rt-tests' cyclictest). */
#include <stdio.h>
#include <time.h>
#include <sched.h>
#include <stdlib.h>
static int cmp(const void*a,const void*b){long x=*(long*)a,y=*(long*)b;return x<y?-1:x>y;}
int main(){struct sched_param sp={.sched_priority=60};int ok=sched_setscheduler(0,SCHED_FIFO,&sp);
 int n=15000;long*lat=malloc(n*sizeof(long));struct timespec t,now;clock_gettime(CLOCK_MONOTONIC,&t);
 for(int i=0;i<n;i++){t.tv_nsec+=1000000;if(t.tv_nsec>=1000000000){t.tv_nsec-=1000000000;t.tv_sec++;}
  clock_nanosleep(CLOCK_MONOTONIC,TIMER_ABSTIME,&t,NULL);clock_gettime(CLOCK_MONOTONIC,&now);
  lat[i]=(now.tv_sec-t.tv_sec)*1000000000L+(now.tv_nsec-t.tv_nsec);}
 qsort(lat,n,sizeof(long),cmp);int over=0;for(int i=0;i<n;i++)if(lat[i]>1000000)over++;
 printf("C clock_nanosleep fifo=%d: p50 %ld p99 %ld p99.9 %ld max %ld us, >1ms %d\n",ok==0,lat[n/2]/1000,lat[n*99/100]/1000,lat[n*999/1000]/1000,lat[n-1]/1000,over);}
